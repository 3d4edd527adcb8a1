"""Every function and class of ``soc_rllib`` is reached from code a user runs, not only from tests.

A name is live when the library's module-level code (exports, registrations,
constants), the benchmarks, the cluster scripts, the tune configs or the
package's entry points refer to it, or when a live function or class does.
What is left is dead code, or code only the tests call: both fail here.
Methods of live classes are checked too: a method is live when live code
refers to its name, or when a framework calls it (a dunder, an ``@override``
of RLlib, a pydantic validator, or one of ``FRAMEWORK_METHODS``).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
USER_SOURCES = ("benchmarks", "cluster")
USER_FILES = ("pyproject.toml",)
IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

# Reviewed exceptions, each with its reason: public API that only a user's own code calls.
PUBLIC_API: dict[str, str] = {}
FRAMEWORK_DECORATORS = {"override", "field_validator", "model_validator"}
FRAMEWORK_METHODS = {
    "forward": "torch.nn.Module.__call__ and autograd.Function.apply",
    "backward": "autograd.Function",
    "extra_repr": "torch.nn.Module.__repr__",
    "on_trial_result": "Tune's Callback and TrialScheduler",
    "on_trial_add": "Tune's TrialScheduler",
    "on_trial_complete": "Tune's TrialScheduler",
    "set_search_properties": "Tune's TrialScheduler (the TuneConfig's metric and mode)",
    "debug_string": "Tune's TrialScheduler (the progress report)",
    "build_env_to_module_connector": "RLlib's AlgorithmConfig (not decorated there)",
    "build_learner_connector": "RLlib's AlgorithmConfig (not decorated there)",
    "_get_obs": "gymnasium's MujocoEnv",
}
"""Method names a framework calls by name, with the caller."""


def referenced_names(tree: ast.AST) -> set[str]:
    """Names, attributes, imports and identifiers inside string values (not docstrings, not ``__all__``)."""
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            skipped.add(id(node.value))
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            skipped.update(id(child) for child in ast.walk(node.value))
    names: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.alias):
            names.add(node.name.rsplit(".", 1)[-1])
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names.update(IDENTIFIER.findall(node.value))
    return names


def package_definitions(root: Path) -> tuple[dict[str, set[str]], dict[str, str], set[str]]:
    """Each top-level function or class: what its body refers to and where it lives; and the module-level refs."""
    bodies: dict[str, set[str]] = {}
    homes: dict[str, str] = {}
    module_level: set[str] = set()
    for path in sorted((root / "soc_rllib").rglob("*.py")):
        tree = ast.parse(path.read_text())
        for statement in tree.body:
            if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                bodies.setdefault(statement.name, set()).update(referenced_names(statement))
                homes.setdefault(statement.name, f"{path.relative_to(root)}:{statement.lineno}")
            else:
                module_level |= referenced_names(statement)
    return bodies, homes, module_level


def user_references(root: Path) -> set[str]:
    names: set[str] = set()
    for folder in USER_SOURCES:
        for path in (root / folder).rglob("*.py"):
            names |= referenced_names(ast.parse(path.read_text()))
    for path in [*(root / "tune_configs").rglob("*.yaml"), *(root / name for name in USER_FILES)]:
        names.update(IDENTIFIER.findall(path.read_text()))
    return names


def unreached_definitions(root: Path = ROOT) -> dict[str, str]:
    """Top-level functions and classes of ``root/soc_rllib`` that no user-facing code reaches."""
    bodies, homes, module_level = package_definitions(root)
    live = (module_level | user_references(root) | set(PUBLIC_API)) & bodies.keys()
    frontier = list(live)
    while frontier:
        for name in bodies[frontier.pop()] & bodies.keys():
            if name not in live:
                live.add(name)
                frontier.append(name)
    return {name: home for name, home in homes.items() if name not in live}


def _decorator_names(function: ast.FunctionDef) -> set[str]:
    names = set()
    for decorator in function.decorator_list:
        node = decorator.func if isinstance(decorator, ast.Call) else decorator
        names.add(node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", ""))
    return names


def unreached_methods(root: Path = ROOT) -> dict[str, str]:
    """Methods of the live classes that neither live code nor a framework calls: ``Class.method`` -> home."""
    unreached_top = unreached_definitions(root)
    references = user_references(root)
    methods: dict[str, tuple[set[str], str, bool]] = {}  # "Class.method" -> (refs, home, called by a framework)
    for path in sorted((root / "soc_rllib").rglob("*.py")):
        for statement in ast.parse(path.read_text()).body:
            if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if statement.name in unreached_top:
                    continue
                if isinstance(statement, ast.FunctionDef | ast.AsyncFunctionDef):
                    references |= referenced_names(statement)
                    continue
                for item in statement.body:
                    if not isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                        references |= referenced_names(item)
                        continue
                    hooked = (item.name.startswith("__") and item.name.endswith("__")) or bool(
                        _decorator_names(item) & FRAMEWORK_DECORATORS
                    )
                    home = f"{path.relative_to(root)}:{item.lineno}"
                    methods[f"{statement.name}.{item.name}"] = (referenced_names(item), home, hooked)
                references |= {name for base in statement.bases for name in referenced_names(base)}
            else:
                references |= referenced_names(statement)
    live: set[str] = set()
    grown = True
    while grown:
        grown = False
        for key, (refs, _, hooked) in methods.items():
            name = key.split(".", 1)[1]
            if key not in live and (hooked or name in FRAMEWORK_METHODS or name in references):
                live.add(key)
                references |= refs
                grown = True
    return {key: home for key, (_, home, _) in methods.items() if key not in live}


def test_every_function_and_class_is_reached_from_user_code():
    unreached = unreached_definitions()
    listing = "\n".join(f"  {name} ({home})" for name, home in sorted(unreached.items()))
    assert not unreached, f"defined in soc_rllib but reached only from tests, or from nowhere:\n{listing}"


def test_every_method_of_a_live_class_is_called_by_live_code_or_a_framework():
    unreached = unreached_methods()
    listing = "\n".join(f"  {name} ({home})" for name, home in sorted(unreached.items()))
    assert not unreached, f"methods that only tests call, or nothing:\n{listing}"


def test_the_method_scan_follows_calls_and_knows_the_framework_hooks(tmp_path):
    package = tmp_path / "soc_rllib"
    package.mkdir()
    (package / "model.py").write_text(
        "class Net:\n"
        "    def forward(self):\n        return self.helper()\n\n"
        "    def helper(self):\n        return 1\n\n"
        "    def tested_only(self):\n        return 2\n\n"
        "    @override(Base)\n    def hook(self):\n        return 3\n\n"
        "NET = Net()\n"
    )
    (tmp_path / "tune_configs").mkdir()
    (tmp_path / "pyproject.toml").write_text("")
    assert set(unreached_methods(tmp_path)) == {"Net.tested_only"}


def test_the_scan_finds_dead_and_test_only_functions_and_follows_calls(tmp_path):
    package = tmp_path / "soc_rllib"
    package.mkdir()
    (package / "helpers.py").write_text(
        "def used():\n    return called_by_used()\n\n"
        "def called_by_used():\n    return 1\n\n"
        "def tested_only():\n    return used()\n\n"
        "def named_in_a_config():\n    return 2\n\n"
        "VALUE = used()\n"
    )
    (tmp_path / "tune_configs").mkdir()
    (tmp_path / "tune_configs" / "a.yaml").write_text("callback: soc_rllib.helpers.named_in_a_config\n")
    (tmp_path / "pyproject.toml").write_text("")
    assert set(unreached_definitions(tmp_path)) == {"tested_only"}
