"""The add-on's modules import one way: no module imports (at its top or inside a function) one that imports
it back, directly or through others. Read from the sources with ast, so it needs no Blender."""
import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "facesynth_blender"


def package_imports(path):
    """The package's own modules that `path` imports anywhere (`from . import a, b`, `from .a import x`)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                names.add(node.module.split(".")[0])
            else:
                names.update(alias.name for alias in node.names)
    return names & {p.stem for p in PACKAGE.glob("*.py")}


def test_the_add_on_imports_in_one_direction():
    graph = {path.stem: package_imports(path) - {path.stem} for path in PACKAGE.glob("*.py") if path.stem != "__init__"}
    assert {"rig", "photo_rig", "mesh_rig", "rig_data", "runtime"} <= set(graph)
    visiting, done = [], set()

    def visit(module):
        if module in done:
            return
        assert module not in visiting, "import cycle: " + " -> ".join(visiting[visiting.index(module):] + [module])
        visiting.append(module)
        for imported in sorted(graph.get(module, ())):
            visit(imported)
        visiting.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)


def test_the_rig_kinds_sit_beneath_the_front():
    assert {"photo_rig", "mesh_rig"} <= package_imports(PACKAGE / "rig.py")
    for kind in ("photo_rig", "mesh_rig", "rig_data", "mesh_prototypes"):
        assert "rig" not in package_imports(PACKAGE / f"{kind}.py"), kind
