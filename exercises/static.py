"""The static check of a submission: does it import the reference it must write?

Flags, with the line number: an import of a forbidden hmac_mini object (``from M import A``,
``import M`` followed by ``M.A``, any alias), a string naming a forbidden module (an import by
name), and the tools that would hide either (``__import__``, ``importlib``, ``exec``,
``eval``, ``compile``, ``runpy``). A flagged exercise scores zero.
"""

from __future__ import annotations

import ast

DYNAMIC = {"__import__", "exec", "eval", "compile", "importlib", "runpy"}


def problems(source: str, forbidden) -> list[str]:
    """What the source does that a submission may not, one line each; empty when clean."""
    try:
        tree = ast.parse(source)
    except SyntaxError as error:
        return [f"the file does not parse: line {error.lineno}: {error.msg}"]
    modules = {m for m, _ in forbidden}
    names = {a for _, a in forbidden}
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", "?")
        if isinstance(node, ast.ImportFrom) and node.module:
            for alias in node.names:
                if alias.name in names and node.module.startswith("hmac_mini"):
                    found.append(f"line {line}: imports {alias.name} from {node.module}, the reference "
                                 "implementation of what this exercise asks you to write")
                if f"{node.module}.{alias.name}" in modules:
                    found.append(f"line {line}: imports the module {node.module}.{alias.name}, which "
                                 "holds the reference implementation")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules:
                    found.append(f"line {line}: imports {alias.name}, which holds the reference "
                                 "implementation")
                if alias.name.split(".")[0] in DYNAMIC:
                    found.append(f"line {line}: imports {alias.name} (dynamic imports are not allowed)")
        elif isinstance(node, ast.Attribute) and node.attr in names:
            found.append(f"line {line}: uses .{node.attr}, the reference implementation")
        elif isinstance(node, ast.Name) and node.id in DYNAMIC:
            found.append(f"line {line}: uses {node.id} (dynamic code is not allowed in a submission)")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            text = node.value.replace("/", ".")
            if any(m in text for m in modules):
                found.append(f"line {line}: names the reference module in a string")
    return sorted(set(found))
