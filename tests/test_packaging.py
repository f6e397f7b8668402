"""The installed package: it holds every shipped study (a non-editable install, `pip install .`,
ships only the packages pyproject.toml lists, so a study directory missing from the list works from
a checkout and fails after a wheel install), and its imports run one way, without cycles."""

import ast
import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_every_study_package_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    studies = {f"usooc_mj.studies.{d.name}" for d in (ROOT / "studies").iterdir() if (d / "__init__.py").is_file()}
    assert studies, "no study packages found"
    assert studies - listed == set()


def _installed_modules():
    """name → source file of every module the wheel installs: the .py files of each package that
    pyproject.toml lists, found where its package-dir puts it."""
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    where = setuptools.get("package-dir", {})
    modules = {}
    for package in setuptools["packages"]:
        mapped = max((p for p in where if package == p or package.startswith(p + ".")), key=len, default=None)
        folder = (ROOT / where[mapped] / pathlib.Path(*package[len(mapped) + 1:].split(".")) if mapped
                  else ROOT / pathlib.Path(*package.split(".")))
        for file in folder.glob("*.py"):
            modules[package if file.stem == "__init__" else f"{package}.{file.stem}"] = file
    return modules


def _import_graph(modules):
    """module → the package's modules it imports anywhere in its file, at the top or inside a
    function (`from P import m` counts as importing P.m when that is a module, else P). Importing a
    submodule is not counted as importing its package: Python runs the package's __init__ first in
    any case, so that cannot close a cycle of its own."""
    graph = {}
    for name, file in modules.items():
        package = name if file.stem == "__init__" else name.rsplit(".", 1)[0]
        imported = set()
        for node in ast.walk(ast.parse(file.read_text(), str(file))):
            if isinstance(node, ast.Import):
                imported.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([node.module] if node.module else []))
                imported.update(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                                for alias in node.names)
        graph[name] = {m for m in imported if m in modules and m != name}
    return graph


def _a_cycle(graph):
    """One cycle of `graph` as a list of modules (its first repeated at the end), or None."""
    state, path = {}, []  # state: 1 on the current path, 2 finished

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_a_cycle_and_only_a_cycle():
    assert _a_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert _a_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_module_of_the_package_imports_itself_back():
    """Imports run one way: no chain of imports among usooc_mj's modules (the shipped studies
    included) leads back to where it started, not even through an import inside a function, which
    would only hide the cycle until the function runs."""
    modules = _installed_modules()
    assert {"usooc_mj.sweep", "usooc_mj.studies", "usooc_mj.studies.arm.triggered"} <= set(modules)
    cycle = _a_cycle(_import_graph(modules))
    assert cycle is None, " → ".join(cycle)
