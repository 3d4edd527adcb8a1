# The image of the KubeRay pods: Ray's CPU image with soc-rllib installed.
#   docker build -f cluster/kuberay/Dockerfile -t REGISTRY/soc-rllib:0.1.0 .   (from the repository root)
FROM rayproject/ray:2.61.0-py311-cpu
# The CPU build of torch: the default index would pull a multi-GB CUDA build.
RUN pip install --no-cache-dir "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu
COPY --chown=ray:users . /home/ray/soc-rllib
RUN pip install --no-cache-dir -e /home/ray/soc-rllib
WORKDIR /home/ray/soc-rllib
