# A long-lived RayCluster for soc-rllib: submit experiments to it with `ray job submit`
# (kubectl port-forward svc/soc-rllib-head-svc 8265:8265, see cluster/README.md).
apiVersion: ray.io/v1
kind: RayCluster
metadata:
  name: soc-rllib
spec:
  rayVersion: "2.61.0"
  # Ray 2.61 starts every node with token authentication: KubeRay (v1.5.1 or newer) makes the token,
  # a Secret named after the cluster, and gives it to every pod (cluster/README.md, "Authentication").
  authOptions: {mode: token}
  enableInTreeAutoscaling: true
  headGroupSpec:
    rayStartParams:
      dashboard-host: "0.0.0.0"
      num-cpus: "0"  # the head runs the Tune driver, no trials
    template:
      spec:
        containers:
          - name: ray-head
            image: REGISTRY/soc-rllib:0.1.0  # built from cluster/kuberay/Dockerfile (rayproject/ray:2.61.0-py311-cpu)
            resources:
              requests: {cpu: "2", memory: 8Gi}
              limits: {cpu: "2", memory: 8Gi}
            ports:
              - {containerPort: 6379, name: gcs}
              - {containerPort: 8265, name: dashboard}
              - {containerPort: 10001, name: client}
            volumeMounts:
              - {name: results, mountPath: /mnt/shared}
        volumes:
          - name: results
            persistentVolumeClaim: {claimName: soc-rllib-results}
  workerGroupSpecs:
    - groupName: cpu
      replicas: 2
      minReplicas: 0
      maxReplicas: 8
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
