# The MiniGrid table (thesis Table 5.6) as a RayJob on object storage: no shared volume; Tune writes
# results and checkpoints to s3://BUCKET/soc-rllib/minigrid_table, so a pod (or a whole node) that
# dies takes nothing with it, and resubmitting with --resume continues a stopped run.
# Credentials, either way (every pod needs them: trials checkpoint from the workers):
# - an IAM role: annotate the service account `soc-rllib` with eks.amazonaws.com/role-arn (IRSA),
#   a role allowed s3:GetObject, s3:PutObject, s3:ListBucket, s3:DeleteObject on the bucket;
# - keys: `kubectl create secret generic soc-rllib-s3 --from-literal=AWS_ACCESS_KEY_ID=...
#   --from-literal=AWS_SECRET_ACCESS_KEY=... --from-literal=AWS_DEFAULT_REGION=...`.
# For GCS, give gs://BUCKET/soc-rllib and a service account with workload identity.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: soc-rllib-minigrid-table-s3
spec:
  entrypoint: soc-rllib tune tune_configs/thesis/minigrid_table.yaml --storage s3://BUCKET/soc-rllib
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
              envFrom:
                - secretRef: {name: soc-rllib-s3, optional: true}
          serviceAccountName: soc-rllib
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
                envFrom:
                  - secretRef: {name: soc-rllib-s3, optional: true}
            serviceAccountName: soc-rllib
