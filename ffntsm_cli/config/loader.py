"""Load an experiment from YAML, apply ``--set`` overrides, and report errors with positions.

Positions come from PyYAML's composed node tree: every mapping key and value, and every
sequence item, keeps its start mark, so an error at ``controllers[2].m2`` can name the line and
column where that value was written. Overrides from the command line are reported as such.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import yaml
from pydantic import ValidationError

from ffntsm_cli.config.checks import cross_field_problems, label_problems, validated_parts
from ffntsm_cli.config.joint_models import is_joint_document, joint_experiment_model
from ffntsm_cli.config.models import FieldErrors, experiment_model
from ffntsm_cli.config.safe_read import read_config
from ffntsm_cli.model.errors import ConfigError

Path_ = tuple  # a field path: keys and list indices

#: Most YAML nodes (scalars, lists, mappings) in an experiment file: PyYAML's Python parser,
#: which keeps the positions, takes about 0.1 ms per node (10 s for a 1 MB list of numbers).
MAX_YAML_NODES = 10_000
_MERGE_TAG = "tag:yaml.org,2002:merge"
#: The sections whose ``type`` names a plant plugin.
PLANT_SECTIONS = ("plant", "model")


class UnsupportedYAML(yaml.MarkedYAMLError):
    """A YAML feature that experiment files may not use (aliases, merge keys)."""


class _Loader(yaml.SafeLoader):
    """Safe loader that refuses duplicate keys (a common silent typo), aliases (``*name``:
    a few lines of them expand to gigabytes, or into a loop) and merge keys (``<<``)."""

    nodes = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        _check_event(event, self.nodes)
        self.nodes += 1
        return super().compose_node(parent, index)


def _check_event(event, nodes: int) -> None:
    """Refuse an alias, or a node past :data:`MAX_YAML_NODES`."""
    if isinstance(event, yaml.AliasEvent):
        raise UnsupportedYAML(
            None, None, f"YAML aliases (*{event.anchor}) are not supported: experiment "
            "files refuse every alias; write the value out in full", event.start_mark)
    if nodes >= MAX_YAML_NODES:
        raise UnsupportedYAML(None, None, f"more than {MAX_YAML_NODES} YAML nodes (values, "
                              "lists and mappings): the limit for an experiment file",
                              event.start_mark)


def _prescan(text: str) -> None:
    """Refuse aliases and documents over :data:`MAX_YAML_NODES` with libyaml's fast parser
    before the Python one (which keeps positions) runs; a syntax error is left to the
    Python parser, whose messages the errors quote."""
    loader_class = getattr(yaml, "CSafeLoader", None)
    if loader_class is None:  # the Python composer checks the same, only slower
        return
    nodes = 0
    kinds = (yaml.AliasEvent, yaml.ScalarEvent, yaml.SequenceStartEvent,
             yaml.MappingStartEvent)
    try:
        for event in yaml.parse(text, Loader=loader_class):
            if isinstance(event, kinds):
                _check_event(event, nodes)
                nodes += 1
    except UnsupportedYAML:
        raise
    except yaml.YAMLError:
        return


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE_TAG:
            raise UnsupportedYAML(None, None, "YAML merge keys (<<) are not supported: write "
                                  "the keys out in full", key_node.start_mark)
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found duplicate key {key!r}", key_node.start_mark)
        seen[key] = True
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _positions(node, path=(), out=None) -> dict:
    """Map every field path to the ``(line, column)`` (1-based) of its value node."""
    out = {} if out is None else out
    out.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value
            out[path + (key,)] = (v.start_mark.line + 1, v.start_mark.column + 1)
            out[("key",) + path + (key,)] = (k.start_mark.line + 1, k.start_mark.column + 1)
            _positions(v, path + (key,), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _positions(v, path + (i,), out)
    return out


def format_path(path: Path_) -> str:
    """``('controllers', 2, 'm2')`` -> ``controllers[2].m2`` (a key longer than 40
    characters is cut: it is echoed in an error message)."""
    text = ""
    for p in path:
        p = p if not isinstance(p, str) or len(p) <= 40 else p[:37] + "..."
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else str(p))
    return text or "(document)"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Source:
    """Where an experiment's data came from: a file's text and the ``--set`` overrides."""

    def __init__(self, name: str, positions: dict, overrides: dict[Path_, str]):
        self.name = name
        self.positions = positions
        self.overrides = overrides

    def where(self, path: Path_) -> str:
        """``file:line:col`` of ``path`` (or of its nearest ancestor), or the command line
        (an override of ``path``, of an ancestor, or below it when the file has no such
        field)."""
        below = [item for p, item in self.overrides.items()
                 if len(p) > len(path) and p[:len(path)] == tuple(path)]
        for n in range(len(path), -1, -1):
            if path[:n] in self.overrides:
                return f"command line --set {self.overrides[path[:n]]}:"
            if path[:n] in self.positions:
                if n < len(path) and below:  # not in the file: an override created it
                    return f"command line --set {below[0]}:"
                line, col = self.positions[path[:n]]
                where = f"{self.name}:{line}:{col}"
                if below:  # a check of the whole section, which an override changed
                    where += f" (with --set {', --set '.join(below)})"
                return where
        return self.name


def _resolve_loc(data: Any, loc: tuple) -> tuple[Path_, Any, bool]:
    """Turn a pydantic ``loc`` into a path through ``data`` (dropping union member tags).

    Returns the path, the value found there and whether the value exists.
    """
    path: list = []
    cur = data
    found = True
    for i, part in enumerate(loc):
        if isinstance(cur, dict) and part in cur:
            path.append(part)
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            path.append(part)
            cur = cur[part]
        elif isinstance(cur, dict) and cur.get("type") == part:
            continue  # discriminated-union tag
        elif i == len(loc) - 1 and isinstance(part, str) and isinstance(cur, dict):
            path.append(part)
            found = False
        else:
            continue  # a union member name such as 'float' or 'function-after[...]'
    return tuple(path), cur, found


def _message(err: dict) -> str:
    kind = err["type"]
    msg = err["msg"]
    if kind == "value_error" and msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return "unknown field (not allowed here)"
    if kind == "union_tag_invalid":
        return msg
    return msg


def _describe(errors: list[dict], data: Any, source: Source) -> list[str]:
    from ffntsm_cli.model import registry

    lines = []
    for err in errors:
        ctx_error = (err.get("ctx") or {}).get("error")
        if isinstance(ctx_error, FieldErrors):
            for sub, msg in ctx_error.items:
                path = tuple(err["loc"]) + tuple(sub)
                _, value, found = _resolve_loc(data, path)
                lines.append(_line(source, path, value if found else None, found, msg))
            continue
        path, value, found = _resolve_loc(data, tuple(err["loc"]))
        msg = _message(err)
        if err["type"] == "union_tag_invalid" and path:
            group = registry.PLANTS if path[0] in PLANT_SECTIONS else registry.CONTROLLERS
            tag = (err.get("ctx") or {}).get("tag")
            known = ", ".join(registry.plugins(group))
            msg = f"unknown type {tag!r}{registry.suggestion(tag, group)} (known: {known})"
            path = path + ("type",)
            value, found = tag, True
        elif err["type"] == "literal_error" and path and path[-1] == "type":
            group = registry.PLANTS if path[0] in PLANT_SECTIONS else registry.CONTROLLERS
            known = ", ".join(registry.plugins(group))
            msg = f"unknown type {value!r}{registry.suggestion(value, group)} (known: {known})"
        elif err["type"] == "extra_forbidden":
            lines.append(_line(source, ("key",) + path, None, False, msg, shown=path))
            continue
        lines.append(_line(source, path, value, found and err["type"] != "missing", msg))
    return lines


def _line(source: Source, path, value, show_value: bool, msg: str, shown=None) -> str:
    shown = path if shown is None else shown
    where = source.where(path) if path[:1] != ("key",) else _key_where(source, path)
    val = f" = {_short(value)}" if show_value and not isinstance(value, dict | list) else ""
    return f"{where} {format_path(shown)}{val}: {msg}"


def _key_where(source: Source, key_path) -> str:
    if key_path in source.positions:
        line, col = source.positions[key_path]
        return f"{source.name}:{line}:{col}"
    return source.where(key_path[1:])


def _yaml_error(name: str, text: str, exc: yaml.YAMLError) -> ConfigError:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    if mark is None:
        return ConfigError(f"{name}: YAML error: {problem}")
    kind = "YAML error" if isinstance(exc, UnsupportedYAML) else "YAML syntax error"
    lines = [f"{name}:{mark.line + 1}:{mark.column + 1} {kind}: {problem}"]
    src = text.splitlines()
    if 0 <= mark.line < len(src):  # a window of the line around the column
        start = max(0, mark.column - 60)
        shown = ("..." if start else "") + src[mark.line][start:start + 100]
        lines.append(f"    {mark.line + 1:4d} | {shown}")
        lines.append("         | " + " " * (mark.column - start + (3 if start else 0)) + "^")
    return ConfigError(lines)


def parse_override(item: str) -> tuple[Path_, Any]:
    """Parse ``a.b.0.c=value`` into a path and a YAML-parsed value.

    Raises
    ------
    ConfigError
        When the override has no ``=`` or an empty path.
    """
    if "=" not in item:
        raise ConfigError(f"command line --set {item}: expected PATH=VALUE, "
                          "e.g. controllers.0.alpha1=2.5")
    key, raw = item.split("=", 1)
    parts = [p for p in key.strip().split(".")]
    if not key.strip() or any(not p for p in parts):
        raise ConfigError(f"command line --set {item}: empty field path")
    path = tuple(int(p) if p.isdigit() else p for p in parts)
    return path, parse_value(raw)


def parse_value(raw: str) -> Any:
    """A value given on the command line, read as YAML (with the file's rules: no aliases,
    no merge keys, no duplicate keys); text that is not such YAML stays the string itself."""
    if not raw.strip():
        return ""
    try:
        return yaml.load(raw, Loader=_Loader)
    except (yaml.YAMLError, RecursionError):
        return raw


def _parse(name: str, text: str):
    """The composed node tree (for the positions) and the document built from it."""
    try:
        _prescan(text)
        loader = _Loader(text)  # its reader refuses control characters at once
        try:
            node = loader.get_single_node()
            return node, (loader.construct_document(node) if node is not None else None)
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        raise _yaml_error(name, text, exc) from None
    except RecursionError:
        raise ConfigError(f"{name}: the document is nested too deeply") from None


def apply_override(data: Any, path: Path_, value: Any, item: str) -> None:
    """Set ``data[path] = value`` in place, creating mappings as needed."""
    cur = data
    for i, part in enumerate(path[:-1]):
        if isinstance(cur, list):
            if not isinstance(part, int) or not 0 <= part < len(cur):
                raise ConfigError(f"command line --set {item}: {format_path(path[:i])} is a "
                                  f"list; its index must be a whole number from 0 to "
                                  f"{len(cur) - 1}, got {part!r}")
            cur = cur[part]
        elif isinstance(cur, dict):
            if part not in cur or not isinstance(cur[part], dict | list):
                cur[part] = {}
            cur = cur[part]
        else:
            raise ConfigError(f"command line --set {item}: {format_path(path[:i])} "
                              "is not a mapping or a list")
    last = path[-1]
    if isinstance(cur, list):
        if not isinstance(last, int) or not 0 <= last < len(cur):
            raise ConfigError(f"command line --set {item}: {format_path(path[:-1])} is a "
                              f"list; its index must be a whole number from 0 to "
                              f"{len(cur) - 1}, got {last!r}")
    elif not isinstance(cur, dict):
        raise ConfigError(f"command line --set {item}: {format_path(path[:-1])} "
                          "is not a mapping or a list")
    cur[last] = value


def mark_user_source(data: dict, paths: list[Path_]) -> None:
    """A controller whose parameters were overridden carries ``source: user``."""
    for path in paths:
        if (len(path) >= 3 and path[0] == "controllers" and isinstance(path[1], int)
                and path[2] not in ("source", "note", "label")):
            ctrl = data.get("controllers", [])
            if 0 <= path[1] < len(ctrl) and isinstance(ctrl[path[1]], dict):
                ctrl[path[1]]["source"] = "user"


def validate_data(data: Any, source: Source):
    """Validate a parsed document into an :class:`Experiment`; raise one ConfigError with
    every problem found."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source.name}:1:1 the experiment file must be a mapping of "
                          f"fields (name, plant, controllers, ...), got {type(data).__name__}")
    joint = is_joint_document(data)  # a plant of n > 1 joints: docs/multi_joint.md
    model = joint_experiment_model() if joint else experiment_model()
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        lines = _describe(exc.errors(include_url=False), data, source)
        if not joint:
            lines += [x for x in _cross_field_lines(model, data, source) if x not in lines]
        if len(lines) > 1:
            lines.append(f"({len(lines)} errors in {source.name})")
        raise ConfigError(lines) from None
    except RecursionError:
        raise ConfigError(f"{source.name}: the document is nested too deeply") from None


def _cross_field_lines(model, data: dict, source: Source) -> list[str]:
    """The errors of the checks across fields that pydantic skipped because some field was
    invalid: run on the fields that are valid on their own, so one report holds them all."""
    problems = cross_field_problems(validated_parts(model, data))
    controllers = data.get("controllers")
    if isinstance(controllers, list):
        labels = [c.get("label") if isinstance(c, dict) else None for c in controllers]
        problems += [(("controllers", *path), msg) for path, msg in label_problems(labels)]
    lines = []
    for path, msg in problems:
        _, value, found = _resolve_loc(data, tuple(path))
        lines.append(_line(source, tuple(path), value if found else None, found, msg))
    return lines


#: The name that error lines give an experiment loaded from a mapping instead of a file.
DICT_SOURCE = "<dict>"


def load_experiment(path, overrides: list[str] | tuple = ()):
    """Read, override and validate an experiment file (or an already parsed mapping).

    Parameters
    ----------
    path : str, Path or mapping
        The YAML file, or the experiment as a mapping of fields (what ``yaml.safe_load`` of
        such a file gives). A mapping is copied, never modified; its error lines name it
        ``<dict>`` instead of ``file:line:col``.
    overrides : list of str
        ``PATH=VALUE`` items (``controllers.0.alpha1=2.5``); values are parsed as YAML.

    Returns
    -------
    (experiment, data) : tuple
        The validated model and the raw document after overrides.

    Raises
    ------
    ConfigError
        For an unreadable file, a YAML syntax error or any invalid field, with positions; its
        ``lines`` are every line that ``ffntsm validate`` prints.
    """
    if isinstance(path, Mapping):
        return _load_data(DICT_SOURCE, copy.deepcopy(dict(path)), {}, overrides)
    name = str(path)
    text = read_config(path)
    node, data = _parse(name, text)
    if data is None and not overrides:
        raise ConfigError(f"{name}:1:1 the experiment file is empty")
    positions = _positions(node) if node is not None else {(): (1, 1)}
    data = copy.deepcopy(data) if data is not None else {}
    return _load_data(name, data, positions, overrides)


def _load_data(name: str, data, positions: dict, overrides):
    """Apply the overrides to ``data`` (a private copy) and validate it."""
    applied: dict[Path_, str] = {}
    for item in overrides:
        opath, value = parse_override(item)
        if not isinstance(data, dict):
            break
        apply_override(data, opath, value, item)
        applied[opath] = item
    if isinstance(data, dict):
        mark_user_source(data, list(applied))
    experiment = validate_data(data, Source(name, positions, applied))
    return experiment, data


def resolved_yaml(experiment) -> str:
    """A validated experiment as YAML, every default written out (``config.resolved.yaml``,
    ``sweep.resolved.yaml``): loading the text gives the same experiment.

    Parameters
    ----------
    experiment : Experiment
        What :func:`load_experiment` returned.

    Returns
    -------
    str
    """
    data = experiment.model_dump(mode="json", by_alias=True)
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
