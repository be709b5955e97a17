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
from ridecalc.input import safefile

Location = tuple[str, int]


class Locations(dict):
    """Each key path's ``(file, line)`` in the file that gives it last down a ``car:`` chain (where
    its value comes from); ``first``: the same in the file that gives it first (the car file, for a
    section a setup overrides), where a mapping lives, and so where a key missing from it is told.
    The empty path is the top mapping of the file at the end of the chain."""

    def __init__(self, items=(), first: dict | None = None):
        super().__init__(items)
        self.first: dict[tuple, Location] = dict(self if first is None else first)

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


MAX_DEPTH = 32       # a setup's deepest key is about 6 levels down
MAX_NODES = 100_000  # a car file has a few hundred; aliases must not multiply a small file into millions


class _Builder:
    """Builds the data of one document, keeping every key's line; refuses an alias that contains
    itself and documents that aliases blow up past MAX_NODES."""

    def __init__(self, file: str, loader: _Loader):
        self.file, self.loader, self.locs = file, loader, {}
        self.count = 0
        self.active: set[int] = set()
        self.built: set[int] = set()
        self.aliased = False

    def build(self, node: yaml.Node, path: tuple) -> Any:
        self.count += 1
        line = node.start_mark.line + 1
        if self.count > MAX_NODES:
            if self.aliased:
                raise InputError(f"{self.file}:{line}: more than {MAX_NODES} values once aliases (*name) are "
                                 "expanded: write the data out, or use fewer nested aliases")
            raise InputError(f"{self.file}:{line}: more than {MAX_NODES} values: a setup has a few hundred; is this "
                             "the right file?")
        if id(node) in self.built:  # a node built before: an alias (*name) to it
            self.aliased = True
        self.built.add(id(node))
        if id(node) in self.active:
            raise InputError(f"{self.file}:{line}: an alias refers to a value that contains it (a loop)")
        self.locs[path] = (self.file, line)
        if len(path) > MAX_DEPTH:
            raise InputError(f"{self.file}:{line}: nested more than {MAX_DEPTH} levels deep "
                             f"(at {'.'.join(map(str, path[:4]))}...): no key of a setup is")
        if isinstance(node, yaml.MappingNode):
            self.active.add(id(node))
            out = self._mapping(node, path)
            self.active.discard(id(node))
            return out
        if isinstance(node, yaml.SequenceNode):
            self.active.add(id(node))
            out = [self.build(item, path + (i,)) for i, item in enumerate(node.value)]
            self.active.discard(id(node))
            return out
        try:
            return self.loader.construct_object(node, deep=True)
        except Exception as exc:  # noqa: BLE001 - PyYAML's constructors raise whatever the tag's parser does
            why = f" ({str(exc)[:120]})" if isinstance(exc, ValueError) else ""
            value = repr(node.value) if len(node.value) <= 60 else f"{node.value[:40]!r}... ({len(node.value)} characters)"
            key = ".".join(str(p) for p in path if p != "<key>")
            raise InputError(f"{self.file}:{line}: {key + ': ' if key else ''}cannot read {value} as a YAML "
                             f"{node.tag.rsplit(':', 1)[-1]}{why}") from None

    def _mapping(self, node: yaml.MappingNode, path: tuple) -> dict:
        out: dict = {}
        for key_node, value_node in node.value:
            line = key_node.start_mark.line + 1
            if not isinstance(key_node, yaml.ScalarNode):
                raise InputError(f"{self.file}:{line}: a key must be a plain name")
            key = self.build(key_node, path + ("<key>",))
            if not isinstance(key, (str, int, float)) or isinstance(key, bool):
                raise InputError(f"{self.file}:{line}: a key must be a plain name (found {key!r})")
            key = str(key)
            if key in out:
                first = self.locs[path + (key,)][1]
                raise InputError(f"{self.file}:{line}: duplicate key "
                                 f"'{'.'.join(map(str, path + (key,)))}' (first given on line {first})")
            self.locs[path + (key,)] = (self.file, line)
            out[key] = self.build(value_node, path + (key,))
            self.locs[path + (key,)] = (self.file, line)
        self.locs.pop(path + ("<key>",), None)
        return out


def load_yaml(path: Path) -> tuple[Any, Locations]:
    """Read one YAML file; return its data and the location of every key path."""
    file = str(path)
    try:
        text = safefile.read_bytes(path, "YAML file", safefile.MAX_YAML_BYTES).decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"{file}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{file}: is a folder, expected a YAML file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except (OSError, RuntimeError) as exc:
        raise InputError(f"{file}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None:
            raise InputError(f"{file}: the file is empty; expected a mapping of keys")
        builder = _Builder(file, loader)
        data = builder.build(node, ())
        locs = Locations(builder.locs)
    except yaml.reader.ReaderError as exc:
        line = text[: exc.position].count("\n") + 1
        raise InputError(f"{file}:{line}: not valid YAML: character U+{exc.character:04X} is not allowed in YAML "
                         "text (a control character)") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark else ""
        raise InputError(f"{file}{line}: not valid YAML: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{file}: not valid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise InputError(f"{file}: nested too deeply to be a setup (mappings or lists inside each other "
                         "hundreds of levels down)") from None
    finally:
        if loader is not None:
            loader.dispose()
    if not isinstance(data, dict):
        raise InputError(f"{file}:1: expected a mapping of keys at the top, found {type(data).__name__}")
    return data, locs


def deep_merge(base: dict, over: dict, base_locs: Locations, over_locs: Locations,
               path: tuple = ()) -> tuple[dict, Locations]:
    """Merge ``over`` into ``base`` key by key (mappings merge, anything else replaces); the
    locations follow (:class:`Locations`: a key replaced is first given where it replaces)."""
    out = dict(base)
    if not path:
        base_locs = base_locs if isinstance(base_locs, Locations) else Locations(base_locs)
        locs = Locations(base_locs, base_locs.first)
    else:
        locs = base_locs
    over_first = over_locs.first if isinstance(over_locs, Locations) else over_locs
    for key, value in over.items():
        sub = path + (key,)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key], locs = deep_merge(out[key], value, locs, over_locs, sub)
        else:
            out[key] = value
            for table in (locs, locs.first):
                for p in [p for p in table if p[: len(sub)] == sub]:
                    del table[p]
        for p, loc in over_locs.items():
            if p[: len(sub)] == sub and (p not in locs or not isinstance(value, dict)):
                locs[p] = loc
        for p, loc in over_first.items():
            if p[: len(sub)] == sub and p not in locs.first:
                locs.first[p] = loc
        locs[sub] = over_locs.get(sub, locs.get(sub))
    return out, locs
