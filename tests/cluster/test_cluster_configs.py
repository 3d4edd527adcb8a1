"""The cluster definitions: Ray's own validation for the launcher config, a schema check for KubeRay."""

from __future__ import annotations

import copy
import re
import shlex
from pathlib import Path

import pytest
import ray
import yaml

from soc_rllib.experiments import load_spec
from soc_rllib.experiments.storage import is_uri

REPO = Path(__file__).parents[2]
CLUSTER = REPO / "cluster"
KUBERAY = CLUSTER / "kuberay"
SHARED_MOUNT = "/mnt/shared"


def launcher_config() -> dict:
    return yaml.safe_load((CLUSTER / "ray-cluster.yaml").read_text())


def validate_launcher(config: dict) -> dict:
    """What `ray up` does before it touches a cloud: fill in the provider defaults, check the schema."""
    from ray.autoscaler._private.util import prepare_config, validate_config

    prepared = prepare_config(copy.deepcopy(config))
    validate_config(prepared)
    return prepared


def test_the_launcher_config_passes_rays_validation():
    config = validate_launcher(launcher_config())
    head = config["available_node_types"][config["head_node_type"]]
    workers = [node for name, node in config["available_node_types"].items() if name != config["head_node_type"]]
    assert head["resources"] == {"CPU": 0}, "trials belong on the workers"
    assert workers and all(0 <= node["min_workers"] <= node["max_workers"] <= config["max_workers"] for node in workers)
    setup = "\n".join(config["setup_commands"])
    assert "torch==2.13.0" in setup and "download.pytorch.org/whl/cpu" in setup
    (package_dir,) = [target for target, source in config["file_mounts"].items() if source == "."]
    assert f"pip install --quiet -e {package_dir}" in setup
    assert SHARED_MOUNT in setup
    profiles = {node["node_config"].get("IamInstanceProfile", {}).get("Name") for node in [head, *workers]}
    assert len(profiles) == 1 and None not in profiles, "every node needs the bucket's credentials"


def test_rays_validation_rejects_a_broken_launcher_config():
    config = launcher_config()
    config["available_node_types"]["cpu_worker"]["max_workers"] = "eight"
    with pytest.raises(Exception, match="not of type 'integer'"):
        validate_launcher(config)


# ------------------------------------------------------------------ KubeRay: no CRD schema offline


def check_pod_template(template: dict, where: str, claims: set[str], object_storage: bool = False) -> list[str]:
    """Images, limits, and the storage: the shared claim at /mnt/shared, or (object storage) credentials."""
    problems = []
    spec = template.get("spec", {})
    volumes = {volume["name"]: volume for volume in spec.get("volumes", [])}
    containers = spec.get("containers") or []
    if not containers:
        problems.append(f"{where}: no containers")
    for container in containers:
        image = container.get("image", "")
        if not image:
            problems.append(f"{where}: container {container.get('name')} has no image")
        limits = container.get("resources", {}).get("limits", {})
        if "cpu" not in limits or "memory" not in limits:
            problems.append(f"{where}: container {container.get('name')} needs cpu and memory limits")
        if object_storage:
            secrets = [source["secretRef"] for source in container.get("envFrom", []) if "secretRef" in source]
            if not spec.get("serviceAccountName") and not secrets:
                problems.append(f"{where}: object storage needs a serviceAccountName (an IAM role) or a secret's keys")
            continue
        mounts = {mount["mountPath"]: mount["name"] for mount in container.get("volumeMounts", [])}
        volume = volumes.get(mounts.get(SHARED_MOUNT, ""), {})
        claim = volume.get("persistentVolumeClaim", {}).get("claimName")
        if claim not in claims:
            problems.append(f"{where}: {SHARED_MOUNT} must mount a shared claim of {sorted(claims)}, got {claim!r}")
    return problems


def check_ray_cluster_spec(spec: dict, where: str, claims: set[str], object_storage: bool = False) -> list[str]:
    problems = []
    if spec.get("rayVersion") != ray.__version__:
        problems.append(f"{where}.rayVersion: {spec.get('rayVersion')!r}, the package is tested with {ray.__version__}")
    if spec.get("authOptions", {}).get("mode") != "token":
        problems.append(f"{where}.authOptions.mode: must be 'token' (Ray {ray.__version__}'s nodes start with a token)")
    groups = [("headGroupSpec", spec.get("headGroupSpec"))] + [
        (f"workerGroupSpecs[{index}]", group) for index, group in enumerate(spec.get("workerGroupSpecs", []))
    ]
    if groups[0][1] is None or len(groups) < 2:
        problems.append(f"{where}: needs a headGroupSpec and at least one workerGroupSpecs entry")
    for name, group in groups:
        if group is None:
            continue
        for key, value in group.get("rayStartParams", {}).items():
            if not isinstance(value, str):
                problems.append(f"{where}.{name}.rayStartParams.{key}: KubeRay takes strings, got {value!r}")
        replicas_ok = group.get("minReplicas", 0) <= group.get("replicas", 0) <= group.get("maxReplicas", -1)
        if name != "headGroupSpec" and not replicas_ok:
            problems.append(f"{where}.{name}: needs minReplicas <= replicas <= maxReplicas")
        problems += check_pod_template(group.get("template", {}), f"{where}.{name}.template", claims, object_storage)
    if groups[0][1] and groups[0][1].get("rayStartParams", {}).get("num-cpus") != "0":
        problems.append(f"{where}.headGroupSpec: num-cpus must be '0' so that trials run on the workers")
    return problems


def check_kuberay(documents: dict[str, dict], claims: set[str]) -> list[str]:
    problems = []
    for file, document in documents.items():
        if document.get("apiVersion") != "ray.io/v1":
            problems.append(f"{file}: apiVersion must be ray.io/v1")
        kind = document.get("kind")
        if kind == "RayCluster":
            problems += check_ray_cluster_spec(document.get("spec", {}), f"{file}: spec", claims)
        elif kind == "RayJob":
            spec = document.get("spec", {})
            words = shlex.split(spec.get("entrypoint", ""))
            storage = words[words.index("--storage") + 1] if "--storage" in words[:-1] else ""
            object_storage = is_uri(storage)
            if words[:2] != ["soc-rllib", "tune"] or len(words) < 3:
                problems.append(f"{file}: spec.entrypoint must be `soc-rllib tune FILE ...`, got {words}")
            else:
                load_spec(REPO / words[2])  # the experiment file exists in the image and is valid
                if not storage.startswith(SHARED_MOUNT) and not object_storage:
                    problems.append(
                        f"{file}: spec.entrypoint --storage must be on {SHARED_MOUNT} or a bucket URI, got {storage!r}"
                    )
            cluster = spec.get("rayClusterSpec", {})
            problems += check_ray_cluster_spec(cluster, f"{file}: spec.rayClusterSpec", claims, object_storage)
            if spec.get("shutdownAfterJobFinishes") is not True:
                problems.append(f"{file}: spec.shutdownAfterJobFinishes must be true (no idle cluster left behind)")
        else:
            problems.append(f"{file}: unexpected kind {kind!r}")
    return problems


KUBERAY_MANIFESTS = ("raycluster.yaml", "rayjob.yaml", "rayjob-s3.yaml")


def kuberay_documents() -> dict[str, dict]:
    return {name: yaml.safe_load((KUBERAY / name).read_text()) for name in KUBERAY_MANIFESTS}


def shared_claims() -> set[str]:
    claim = yaml.safe_load((KUBERAY / "pvc.yaml").read_text())
    assert claim["kind"] == "PersistentVolumeClaim" and "ReadWriteMany" in claim["spec"]["accessModes"]
    return {claim["metadata"]["name"]}


def test_the_kuberay_manifests_pass_the_schema_check():
    documents = kuberay_documents()
    assert check_kuberay(documents, shared_claims()) == []
    assert {document["kind"] for document in documents.values()} == {"RayCluster", "RayJob"}
    assert "minigrid_table.yaml" in documents["rayjob.yaml"]["spec"]["entrypoint"]
    assert "--storage s3://" in documents["rayjob-s3.yaml"]["spec"]["entrypoint"]
    account = yaml.safe_load((KUBERAY / "serviceaccount.yaml").read_text())
    heads = documents["rayjob-s3.yaml"]["spec"]["rayClusterSpec"]["headGroupSpec"]["template"]["spec"]
    assert account["kind"] == "ServiceAccount" and heads["serviceAccountName"] == account["metadata"]["name"]


def test_the_image_is_rays_image_of_the_tested_version():
    base = re.search(r"^FROM (\S+)", (KUBERAY / "Dockerfile").read_text(), re.MULTILINE).group(1)
    assert base == f"rayproject/ray:{ray.__version__}-py311-cpu"


def drop_the_workers_credentials(documents: dict[str, dict]) -> None:
    """rayjob-s3.yaml's workers with neither a service account nor a secret: they could not write a checkpoint."""
    template = documents["rayjob-s3.yaml"]["spec"]["rayClusterSpec"]["workerGroupSpecs"][0]["template"]["spec"]
    del template["serviceAccountName"]
    for container in template["containers"]:
        del container["envFrom"]


@pytest.mark.parametrize(
    "break_it, expected",
    [
        (lambda docs: docs["raycluster.yaml"]["spec"].update(rayVersion="2.9.0"), "rayVersion"),
        (lambda docs: docs["raycluster.yaml"]["spec"]["workerGroupSpecs"][0].update(maxReplicas=1), "minReplicas"),
        (lambda docs: docs["rayjob.yaml"]["spec"].update(entrypoint="python train.py"), "entrypoint"),
        (lambda docs: docs["rayjob.yaml"]["spec"]["rayClusterSpec"]["headGroupSpec"]["rayStartParams"].update(
            {"num-cpus": 0}), "KubeRay takes strings"),
        (lambda docs: docs["raycluster.yaml"]["spec"]["headGroupSpec"]["template"]["spec"]["volumes"].clear(),
         "/mnt/shared must mount"),
        (lambda docs: docs["rayjob-s3.yaml"]["spec"].update(entrypoint="soc-rllib tune tune_configs/smoke.yaml"
                                                                       " --storage results"), "or a bucket URI"),
        (drop_the_workers_credentials, "object storage needs"),
        (lambda docs: docs["rayjob.yaml"]["spec"]["rayClusterSpec"].pop("authOptions"), "authOptions.mode"),
    ],
)  # fmt: skip
def test_the_schema_check_catches_broken_manifests(break_it, expected):
    documents = kuberay_documents()
    break_it(documents)
    problems = check_kuberay(documents, shared_claims())
    assert any(expected in problem for problem in problems), problems
