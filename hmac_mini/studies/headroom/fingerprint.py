"""The fingerprint of a world's headroom: a hash of the World record, its air plates, its
gains and the code of the force laws and the ideal features (:func:`world_fingerprint`), with
the code read as syntax trees (:func:`code_tree`), so that a frozen headroom file is refused the
day any of them changes (:func:`hmac_mini.studies.headroom.results.frozen_results`). Chapter 8,
'Ideal features: what the hierarchy could buy'.
"""

from __future__ import annotations

import ast
import hashlib
from dataclasses import replace
from pathlib import Path

from hmac_mini.control.gains import adaptive_gains
from hmac_mini.world.latent import air_plate
from hmac_mini.world.worlds import world

PACKAGE = Path(__file__).resolve().parents[2]
"""The ``hmac_mini`` package folder, whose force-law sources :func:`force_law_digest` reads."""

FORCE_LAW_SOURCES = ("world", "studies/headroom/ideal_features.py")
"""What the forces of a headroom flight come from, relative to :data:`PACKAGE`: every module of
the world package (the drag laws and their constants, the air plates, the fans' wind, the latent
processes and their random streams, the named worlds) and the ideal features the structures fly.
A folder covers every module in it, so a new force-law module is covered the day it is added."""


def _one_name_imports(statement: ast.Import | ast.ImportFrom) -> list[ast.stmt]:
    """An import statement as one statement per name it binds."""
    if isinstance(statement, ast.Import):
        return [ast.Import(names=[name]) for name in statement.names]
    return [
        ast.ImportFrom(module=statement.module, names=[name], level=statement.level)
        for name in statement.names
    ]


def _in_one_order(statements: list[ast.stmt]) -> list[ast.stmt]:
    """``statements`` with every run of consecutive imports in one order (one name each, sorted),
    so that sorting or merging imports (``ruff check --select I --fix``) changes nothing."""
    ordered, imports = [], []
    for statement in [*statements, None]:
        if isinstance(statement, (ast.Import, ast.ImportFrom)):
            imports.extend(_one_name_imports(statement))
            continue
        ordered.extend(sorted(imports, key=ast.dump))
        imports = []
        if statement is not None:
            ordered.append(statement)
    return ordered


class _CodeOnly(ast.NodeTransformer):
    """Drops every bare string statement (docstrings, and the strings that document a constant)
    and puts every run of imports in one order."""

    def visit_Expr(self, node: ast.Expr) -> ast.Expr | None:
        documentation = isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
        return None if documentation else node

    def generic_visit(self, node: ast.AST) -> ast.AST:
        super().generic_visit(node)
        for field in ("body", "orelse", "finalbody"):
            statements = getattr(node, field, None)
            if isinstance(statements, list):
                setattr(node, field, _in_one_order(statements))
        return node


def code_tree(source: str) -> str:
    """The syntax tree of Python ``source`` without its bare string statements (docstrings, and
    the strings that document a constant), its imports in one order, as :func:`ast.dump` text.
    Rewording a comment or a docstring, laying the code out differently (line breaks, brackets,
    quotes, trailing commas: what ``ruff format`` changes) or sorting its imports leaves it
    unchanged; any other change to a statement or a constant changes it."""
    return ast.dump(_CodeOnly().visit(ast.parse(source)))


def force_law_digest(package: Path = PACKAGE) -> str:
    """SHA-256 over the code (:func:`code_tree`) of every module of :data:`FORCE_LAW_SOURCES`
    under ``package``, each with its path, in sorted order."""
    digest = hashlib.sha256()
    for entry in FORCE_LAW_SOURCES:
        path = Path(package) / entry
        for module in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(module.relative_to(package).as_posix().encode() + b"\0")
            digest.update(code_tree(module.read_text()).encode() + b"\0")
    return digest.hexdigest()


def world_fingerprint(world_name: str, package: Path = PACKAGE) -> str:
    """A hash of everything that defines a world's flights and its gains: the World record, its
    air plates, its gains and the code of the force laws and ideal features
    (:func:`force_law_digest` of ``package``). Two results files with the same fingerprint were
    flown in the same world, under the same force laws, with the same features and gains. The
    simulator's stepping and the controllers' code are not part of it: the reference flights of
    ``tests/flight/golden.py`` pin those."""
    the_world = world(world_name)
    plates = [
        air_plate(name)
        for name in (the_world.training_plate, the_world.test_plate, the_world.transfer_plate)
    ]
    text = (
        repr(replace(the_world, summary=""))
        + repr(plates)
        + repr(adaptive_gains(world_name))
        + force_law_digest(package)
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]
