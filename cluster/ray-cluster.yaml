# Ray cluster launcher config for soc-rllib on AWS: `ray up cluster/ray-cluster.yaml` from the
# repository root (see cluster/README.md). CPU nodes only: SOC's networks are small and
# the thesis's grids are many independent trials, which Tune spreads over the workers.
#
# Replace before use: the region, the AMI (an Ubuntu 22.04 image of your region) and the storage.
# Storage, one of two (cluster/README.md, "Storage"):
# - a bucket: `--storage s3://BUCKET/soc-rllib`. Every node reads its credentials from the instance
#   profile `soc-rllib-node` below (an IAM role allowed s3:GetObject, s3:PutObject, s3:ListBucket and
#   s3:DeleteObject on the bucket); nothing lives on a node's disk, so a lost node loses no result.
# - a shared mount: `--storage /mnt/shared/results`, the NFS/EFS address in setup_commands.
cluster_name: soc-rllib

# Autoscaling bounds: up to 8 workers of 16 CPUs; idle workers go after 10 minutes.
max_workers: 8
upscaling_speed: 1.0
idle_timeout_minutes: 10

provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    # The head runs the Tune driver (the job) and Ray's services, no trials.
    resources: {CPU: 0}
    node_config:
      InstanceType: m5.xlarge
      ImageId: ami-0123456789abcdef0  # Ubuntu 22.04, x86_64: replace with your region's image
      IamInstanceProfile: {Name: soc-rllib-node}  # the bucket's credentials (see the top)
  cpu_worker:
    min_workers: 1
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c5.4xlarge
      ImageId: ami-0123456789abcdef0  # same image as the head
      IamInstanceProfile: {Name: soc-rllib-node}  # trials checkpoint from the workers

head_node_type: head

# The repository goes to every node; the package is installed from it.
file_mounts:
  /home/ubuntu/soc-rllib: .
rsync_exclude: [".venv", "results", "**/__pycache__"]

setup_commands:
  - sudo apt-get update -y && sudo apt-get install -y python3-pip python3-venv nfs-common
  - python3 -m venv ~/venv && echo 'source ~/venv/bin/activate' >> ~/.bashrc
  # The CPU build of torch (the default index would pull a multi-GB CUDA build).
  - ~/venv/bin/pip install --quiet "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu
  - ~/venv/bin/pip install --quiet -e /home/ubuntu/soc-rllib
  # Shared storage for Tune results and checkpoints (EFS, or any NFS server); drop it when storing in a bucket.
  - sudo mkdir -p /mnt/shared && (mountpoint -q /mnt/shared || sudo mount -t nfs4 -o nfsvers=4.1 fs-0123456789abcdef0.efs.us-west-2.amazonaws.com:/ /mnt/shared) && sudo chown ubuntu /mnt/shared

head_setup_commands:
  - ~/venv/bin/pip install --quiet "boto3>=1.26"

head_start_ray_commands:
  - ~/venv/bin/ray stop
  - ulimit -n 65536; ~/venv/bin/ray start --head --port=6379 --dashboard-host=0.0.0.0 --autoscaling-config=~/ray_bootstrap_config.yaml --disable-usage-stats

worker_start_ray_commands:
  - ~/venv/bin/ray stop
  - ulimit -n 65536; ~/venv/bin/ray start --address=$RAY_HEAD_IP:6379 --disable-usage-stats
