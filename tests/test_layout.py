"""The package's arrows point inward: nav imports only nav and errors, nothing imports cli."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "apf_mj"


def imports(path: Path) -> list[str]:
    """Every module ``path`` imports, absolute, at any depth of the file."""
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names += [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
    return names


def modules(subpackage: str) -> list[Path]:
    return sorted((PACKAGE / subpackage).rglob("*.py"))


@pytest.mark.parametrize("path", modules("nav"), ids=lambda p: p.name)
def test_nav_imports_only_nav_and_errors(path):
    inward = ("apf_mj.nav", "apf_mj.errors")
    outward = [name for name in imports(path)
               if (name.startswith("apf_mj.") and not name.startswith(inward))
               or name.split(".")[0] in ("mujoco", "foxglove", "mcap")]
    assert not outward, f"{path.name} imports {outward}"


def test_nothing_outside_cli_imports_cli():
    offenders = [str(path.relative_to(PACKAGE)) for path in sorted(PACKAGE.rglob("*.py"))
                 if path.parent.name != "cli" and path.name not in ("__main__.py", "_launch.py")
                 and any(name.startswith("apf_mj.cli") for name in imports(path))]
    assert not offenders


def test_the_checker_sees_an_outward_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from apf_mj.sim.loop import run\n    import mujoco\n")
    assert {"apf_mj.sim.loop", "mujoco"} <= set(imports(bad))


def test_every_subpackage_declares_its_public_names():
    for sub in ("nav", "model", "sim", "record", "bench", "cli"):
        tree = ast.parse((PACKAGE / sub / "__init__.py").read_text())
        assert any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                     for t in n.targets) for n in tree.body), sub
