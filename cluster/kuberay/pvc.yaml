# Storage shared by every pod (Tune's storage path, /mnt/shared): results, checkpoints, reports.
# ReadWriteMany needs a storage class that offers it (EFS, Filestore, Azure Files, NFS).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: soc-rllib-results
spec:
  accessModes: [ReadWriteMany]
  storageClassName: efs-sc  # replace with your cluster's ReadWriteMany class
  resources:
    requests:
      storage: 50Gi
