"""Taking the task functions out of a notebook: its code cells, reduced to definitions.

The grader does not trust the kernel that ran the notebook (the student's code could have changed
anything in it), so it rebuilds the functions from the notebook's source: from every code cell, in
order, it keeps the top-level imports, function and class definitions and plain assignments to names
(``g = 9.81``, ``a, b = 1, 2``), and drops everything else (calls such as the check cells, loops,
plots, prints). A later definition of a name replaces an earlier one, as when the cells run top to
bottom. IPython magics are translated first (they become calls, and are dropped).
"""

from __future__ import annotations

import ast
import difflib
from dataclasses import dataclass, field

__all__ = ["CellCode", "NotebookCode", "notebook_code"]


@dataclass
class CellCode:
    """One code cell: its index among all cells, its Python source and the statements kept."""

    index: int
    filename: str
    source: str
    keep: list[int] = field(default_factory=list)  # indices into ast.parse(source).body
    lines: dict[int, int] = field(default_factory=dict)  # statement index -> line number


@dataclass
class NotebookCode:
    cells: list[CellCode]
    syntax_errors: dict[int, str]  # cell index -> message
    defined: dict[str, int]  # top-level name -> index of the last cell that defines it
    functions: set[str]

    def missing_message(self, name: str, raw_cells: dict[int, str]) -> str:
        """Why the function ``name`` is not available, for the report."""
        for index, message in self.syntax_errors.items():
            if f"def {name}" in raw_cells.get(index, ""):
                return f"cell {index} has a syntax error ({message}), so `{name}` could not be read"
        if name in self.defined:
            return f"`{name}` is assigned in cell {self.defined[name]} but is not defined with `def {name}(...)`"
        close = [f for f in sorted(self.functions) if name in f or f in name and len(f) > 2]
        close += [f for f in difflib.get_close_matches(name, sorted(self.functions), n=3, cutoff=0.5) if f not in close]
        close = close[:3]
        text = f"no function named `{name}` is defined in the notebook"
        if close:
            text += f" (found {', '.join(f'`{c}`' for c in close)}: the function must keep its name `{name}`)"
        return text


def _to_python(text: str) -> str:
    try:
        from IPython.core.inputtransformer2 import TransformerManager

        return TransformerManager().transform_cell(text)
    except Exception:  # noqa: BLE001 - IPython missing or confused: comment magics out instead
        return "\n".join("#" + ln if ln.lstrip().startswith(("%", "!", "?")) else ln for ln in text.splitlines()) + "\n"


def _names(target: ast.AST) -> list[str] | None:
    if isinstance(target, ast.Name):
        return [target.id]
    if isinstance(target, (ast.Tuple, ast.List)):
        out = []
        for elt in target.elts:
            inner = _names(elt.value if isinstance(elt, ast.Starred) else elt)
            if inner is None:
                return None
            out += inner
        return out
    return None


def _calls_check(node: ast.AST) -> bool:
    for sub in ast.walk(node):
        if isinstance(sub, ast.Call):
            f = sub.func
            if (isinstance(f, ast.Name) and f.id in ("check", "get_ipython")) or (
                isinstance(f, ast.Attribute) and f.attr in ("check", "run_line_magic", "run_cell_magic", "system", "getoutput")
            ):
                return True
    return False


def _kept_names(node: ast.stmt) -> list[str] | None:
    """The names a kept statement defines, or None if the statement is dropped."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    if isinstance(node, ast.Import):
        return [(a.asname or a.name).split(".")[0] for a in node.names]
    if isinstance(node, ast.ImportFrom):
        return [a.asname or a.name for a in node.names]
    if isinstance(node, ast.Assign):
        names = []
        for t in node.targets:
            inner = _names(t)
            if inner is None:
                return None
            names += inner
        return None if _calls_check(node.value) else names
    if isinstance(node, ast.AnnAssign) and node.value is not None and isinstance(node.target, ast.Name):
        return None if _calls_check(node.value) else [node.target.id]
    return None


def notebook_code(nb: dict) -> NotebookCode:
    """The kept statements of every code cell of the notebook ``nb`` (a parsed .ipynb dict)."""
    cells: list[CellCode] = []
    errors: dict[int, str] = {}
    defined: dict[str, int] = {}
    functions: set[str] = set()
    for index, cell in enumerate(nb.get("cells", [])):
        if not isinstance(cell, dict) or cell.get("cell_type") != "code":
            continue
        raw = cell.get("source", "")
        raw = "".join(raw) if isinstance(raw, list) else str(raw)
        source = _to_python(raw)
        try:
            tree = ast.parse(source)
        except SyntaxError as exc:
            errors[index] = f"line {exc.lineno}: {exc.msg}"
            continue
        cc = CellCode(index, f"<cell {index}>", source)
        for i, node in enumerate(tree.body):
            names = _kept_names(node)
            if names is None:
                continue
            cc.keep.append(i)
            cc.lines[i] = node.lineno
            for n in names:
                defined[n] = index
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions.add(node.name)
            elif isinstance(node, ast.Assign) and isinstance(node.value, (ast.Name, ast.Lambda)):
                functions.update(names)  # `f = g` or `f = lambda ...`: callable under the new name
        if cc.keep:
            cells.append(cc)
    return NotebookCode(cells, errors, defined, functions)
