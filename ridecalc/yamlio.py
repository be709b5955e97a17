"""YAML reading that keeps where every key came from.

PyYAML alone reads ``1e5`` as a string and silently keeps the last of two equal keys; this loader
reads YAML 1.2-style floats as numbers, rejects duplicate keys, and returns, beside the data, a
map from each key path (a tuple of keys and list indices) to its ``(file, line)``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ridecalc.errors import InputError

Location = tuple[str, int]
Locations = dict[tuple, Location]

_FLOAT_RE = re.compile(
    r"""^[-+]?(?:
        [0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
       |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
       |[0-9][0-9_]*[eE][-+]?[0-9]+
       |\.(?:inf|Inf|INF)
       |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """SafeLoader whose float resolver also accepts ``1e5`` and ``-2.2e-4``."""


# Replace the float resolver of the copied table only (not SafeLoader's own).
_Loader.yaml_implicit_resolvers = {
    key: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _build(node: yaml.Node, path: tuple, file: str, locs: Locations, loader: _Loader) -> Any:
    locs[path] = (file, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float)):
                raise InputError(f"{file}:{key_node.start_mark.line + 1}: a key must be a plain name")
            key = str(key)
            if key in out:
                first = locs[path + (key,)][1]
                raise InputError(
                    f"{file}:{key_node.start_mark.line + 1}: duplicate key "
                    f"'{'.'.join(map(str, path + (key,)))}' (first given on line {first})"
                )
            locs[path + (key,)] = (file, key_node.start_mark.line + 1)
            out[key] = _build(value_node, path + (key,), file, locs, loader)
            locs[path + (key,)] = (file, key_node.start_mark.line + 1)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_build(item, path + (i,), file, locs, loader) for i, item in enumerate(node.value)]
    return loader.construct_object(node, deep=True)


def load_yaml(path: Path) -> tuple[Any, Locations]:
    """Read one YAML file; return its data and the location of every key path."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{file}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: cannot be read ({exc})") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise InputError(f"{file}: the file is empty; expected a mapping of keys")
        locs: Locations = {}
        data = _build(node, (), file, locs, loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark else ""
        raise InputError(f"{file}{line}: not valid YAML: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{file}: not valid YAML: {exc}") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise InputError(f"{file}:1: expected a mapping of keys at the top, found {type(data).__name__}")
    return data, locs


def deep_merge(base: dict, over: dict, base_locs: Locations, over_locs: Locations,
               path: tuple = ()) -> tuple[dict, Locations]:
    """Merge ``over`` into ``base`` key by key (mappings merge, anything else replaces)."""
    out = dict(base)
    locs = dict(base_locs) if not path else base_locs
    for key, value in over.items():
        sub = path + (key,)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key], locs = deep_merge(out[key], value, locs, over_locs, sub)
        else:
            out[key] = value
            for p in [p for p in locs if p[: len(sub)] == sub]:
                del locs[p]
        for p, loc in over_locs.items():
            if p[: len(sub)] == sub and (p not in locs or not isinstance(value, dict)):
                locs[p] = loc
        locs[sub] = over_locs.get(sub, locs.get(sub))
    return out, locs
