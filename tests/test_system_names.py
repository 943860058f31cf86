"""The naming rule for systems (README "Layout"): a system takes the ``System`` suffix
only when its plain name is an algorithm's class, and then it must take it."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUFFIX = "System"


def class_names(folder: Path) -> set[str]:
    """The top-level class names of every module under ``folder``."""
    return {node.name for path in folder.rglob("*.py")
            for node in ast.parse(path.read_text()).body if isinstance(node, ast.ClassDef)}


def naming_errors(systems: set[str], algorithms: set[str]) -> list[str]:
    """What breaks the rule: a system named as an algorithm, or a suffix with no namesake."""
    clashes = [f"{name}: an algorithm's name, call it {name}{SUFFIX}"
               for name in sorted(systems & algorithms)]
    needless = [f"{name}: no algorithm {name.removesuffix(SUFFIX)}, drop the suffix"
                for name in sorted(systems)
                if name.endswith(SUFFIX) and name.removesuffix(SUFFIX) not in algorithms]
    return clashes + needless


def test_systems_follow_the_suffix_rule():
    assert naming_errors(class_names(ROOT / "systems"), class_names(ROOT / "beobot_drake")) == []


def test_the_rule_catches_a_clash_and_a_needless_suffix():
    algorithms = {"PathPlanner", "GoalManager"}
    assert naming_errors({"PathPlannerSystem", "GoalManagerSystem", "GridMap"}, algorithms) == []
    assert naming_errors({"PathPlanner", "RoadCannySystem"}, algorithms) == [
        "PathPlanner: an algorithm's name, call it PathPlannerSystem",
        "RoadCannySystem: no algorithm RoadCanny, drop the suffix"]
