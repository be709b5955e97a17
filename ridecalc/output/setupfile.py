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


def written_folder(path: str | Path) -> Path:
    """The folder a setup written to ``path`` is read from, which its relative paths start from: the
    folder of the file actually written, ``path``'s links followed (and judged) as the write follows
    them (``new.yaml`` a link to ``sub/deeper/real.yaml``: ``sub/deeper``). A pipe or a terminal is
    not a folder's file: its relative paths start from the folder ``path`` names."""
    target, streamed = outfile.resolve(path)
    return Path(os.path.abspath(path)).parent if streamed else target.parent


def _relative_files(data, folder: Path):
    """Every absolute ``file:`` value under ``data`` made relative to ``folder`` (a loaded setup's
    files are absolute; the written setup names them from where it lands)."""
    if isinstance(data, dict):
        return {k: os.path.relpath(v, folder) if k == "file" and isinstance(v, str) and os.path.isabs(v)
                else _relative_files(v, folder) for k, v in data.items()}
    if isinstance(data, list):
        return [_relative_files(v, folder) for v in data]
    return data


def write_changes(path: str | Path, original: str | Path, new_setup, keys: list[str], comment: str) -> None:
    """Write ``path``: ``car:`` the original setup, the new name, the keys; ``car:`` and every absolute
    ``file:`` among the keys relative to the folder of the file actually written (:func:`written_folder`),
    so the setup loads where it lands."""
    path = Path(path)
    folder = written_folder(path)
    rel = os.path.relpath(Path(original).resolve(), folder)
    changed = _relative_files(_nested(new_setup.model_dump(), keys), folder)
    doc = {"car": rel, "name": new_setup.name} | _round(changed)
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    outfile.write_text(path, head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
