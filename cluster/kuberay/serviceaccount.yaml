# The service account of rayjob-s3.yaml's pods. On EKS, the annotation maps it to an IAM role (IRSA)
# allowed s3:GetObject, s3:PutObject, s3:ListBucket and s3:DeleteObject on the results bucket; on GKE use
# iam.gke.io/gcp-service-account for workload identity instead. Without it, rayjob-s3.yaml's pods read
# keys from the optional secret soc-rllib-s3.
apiVersion: v1
kind: ServiceAccount
metadata:
  name: soc-rllib
  annotations:
    eks.amazonaws.com/role-arn: arn:aws:iam::ACCOUNT:role/soc-rllib-results
