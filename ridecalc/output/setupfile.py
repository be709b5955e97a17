"""A setup file of changes: it names the setup it starts from (``car:``) and sets only the keys
that changed (``target -o``; later ``optimise -o`` and ``calibrate -o``)."""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from ridecalc.output import outfile


def _nested(data: dict, keys: list[str]) -> dict:
    """The changed ``keys`` (dotted) of ``data`` as nested mappings; a key inside a list writes
    the whole list (a setup's list replaces its car's, it does not merge)."""
    doc: dict = {}
    for key in keys:
        node, src = doc, data
        parts = key.split(".")
        for i, part in enumerate(parts):
            value = src[part]
            if isinstance(value, list) or i == len(parts) - 1:
                node[part] = value
                break
            node = node.setdefault(part, {})
            src = value
    return doc


def _round(x):
    if isinstance(x, float):
        return float(f"{x:.10g}")
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_round(v) for v in x]
    return x


def write_changes(path: str | Path, original: str | Path, new_setup, keys: list[str], comment: str) -> None:
    """Write ``path``: ``car:`` the original setup (relative to ``path``), the new name, the keys."""
    path = Path(path)
    rel = os.path.relpath(Path(original).resolve(), Path(os.path.abspath(path)).parent)
    doc = {"car": rel, "name": new_setup.name} | _round(_nested(new_setup.model_dump(), keys))
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    outfile.write_text(path, head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
