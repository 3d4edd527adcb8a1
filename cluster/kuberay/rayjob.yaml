# The MiniGrid table (thesis Table 5.6) as a RayJob: KubeRay starts a cluster, runs the
# experiment, and removes the cluster when the job ends. Results stay on the shared volume
# (/mnt/shared/results/minigrid_table); resubmitting with --resume continues a stopped run.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: soc-rllib-minigrid-table
spec:
  entrypoint: soc-rllib tune tune_configs/thesis/minigrid_table.yaml --storage /mnt/shared/results
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 600
  rayClusterSpec:
    rayVersion: "2.61.0"
    # Ray 2.61 starts every node with token authentication: KubeRay (v1.5.1 or newer) makes the token,
    # a Secret named after the cluster, and gives it to every pod (cluster/README.md, "Authentication").
    authOptions: {mode: token}
    enableInTreeAutoscaling: true
    headGroupSpec:
      rayStartParams:
        dashboard-host: "0.0.0.0"
        num-cpus: "0"
      template:
        spec:
          containers:
            - name: ray-head
              image: REGISTRY/soc-rllib:0.1.0
              resources:
                requests: {cpu: "2", memory: 8Gi}
                limits: {cpu: "2", memory: 8Gi}
              ports:
                - {containerPort: 6379, name: gcs}
                - {containerPort: 8265, name: dashboard}
              volumeMounts:
                - {name: results, mountPath: /mnt/shared}
          volumes:
            - name: results
              persistentVolumeClaim: {claimName: soc-rllib-results}
    workerGroupSpecs:
      - groupName: cpu
        replicas: 4
        minReplicas: 1
        maxReplicas: 12
        rayStartParams:
          num-cpus: "16"
        template:
          spec:
            containers:
              - name: ray-worker
                image: REGISTRY/soc-rllib:0.1.0
                resources:
                  requests: {cpu: "16", memory: 32Gi}
                  limits: {cpu: "16", memory: 32Gi}
                volumeMounts:
                  - {name: results, mountPath: /mnt/shared}
            volumes:
              - name: results
                persistentVolumeClaim: {claimName: soc-rllib-results}
