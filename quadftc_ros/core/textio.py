"""Bounded reading of text that comes from outside: fault commands off the wire, scenario files,
parameter strings. No rclpy here.

* a size limit before anything is parsed;
* JSON or YAML, where YAML anchors and aliases are refused (a few hundred bytes of aliases
  expand to gigabytes) and so are duplicate keys (the second ``type`` must not silently win);
* NaN and infinities in JSON refused at the parser, nesting depth bounded;
* ``quote`` shows a value in a refusal in at most ~100 characters, and ``printable`` escapes the
  control characters of anything written to a log, so a key holding a newline or an ANSI escape
  cannot forge a log line.
"""

import copy
import json
import re
import reprlib

import yaml

MAX_DEPTH = 32  # nesting of mappings/lists in a command or scenario file
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")

_repr = reprlib.Repr()
_repr.maxstring = 80
_repr.maxother = 80
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 6
_repr.maxlevel = 3


def copy_data(x):
    """A copy of plain data (mappings, lists, scalars, as parsed here): what copy.deepcopy gives
    for it, at a fraction of the cost (no memo: parsed data shares no parts, anchors and aliases
    being refused). Anything else is deep-copied."""
    if isinstance(x, dict):
        return {k: copy_data(v) for k, v in x.items()}
    if isinstance(x, list):
        return [copy_data(v) for v in x]
    if x is None or isinstance(x, (str, int, float, bool)):
        return x
    return copy.deepcopy(x)


def quote(value, limit=100):
    """A value as quoted in a refusal: bounded in time and length, control characters escaped."""
    text = _repr.repr(value)
    text = printable(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def printable(text):
    """``text`` with control characters shown as escapes (\\n, \\x1b, ...)."""
    return _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), str(text))


NAME_MAX = 100  # characters of a name that becomes a folder or file name
_UNSAFE = re.compile(r"[\x00-\x1f\x7f/\\]")


def name_problem(name):
    """Why ``name`` cannot name a folder (one path component: a run folder, a study folder), or
    None: it must be printable, without '/' or '\\', not start with '.' (no '.', '..' or hidden
    folders) and be at most NAME_MAX characters."""
    if not isinstance(name, str) or not name:
        return "expected a non-empty string"
    if _UNSAFE.search(name):
        return f"{quote(name)}: one folder name: no '/', '\\' or control characters"
    if name.startswith("."):
        return f"{quote(name)}: must not start with '.'"
    if len(name) > NAME_MAX:
        return f"at most {NAME_MAX} characters, got {len(name)}"
    return None


class TextError(ValueError):
    """The text could not be read; ``reason`` says why, without echoing it at length."""


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader without anchors, aliases or duplicate keys."""

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise TextError(f"YAML aliases are not accepted (line {event.start_mark.line + 1})")
        if getattr(event, "anchor", None) is not None:
            raise TextError(f"YAML anchors are not accepted (line {event.start_mark.line + 1})")
        depth = getattr(self, "_depth", 0)
        if depth > MAX_DEPTH:
            raise TextError(f"nested deeper than {MAX_DEPTH} levels")
        self._depth = depth + 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:  # an unhashable key (a list): the mapping check below refuses it
                raise TextError(f"a mapping key must be a string, got {quote(key)}") from None
            if duplicate:
                raise TextError(f"duplicate key {quote(key)} (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep)


def _refuse_constant(name):
    raise TextError(f"{name} is not a number this package accepts")


def _finite_float(text):
    v = float(text)
    if v != v or v in (float("inf"), float("-inf")):
        _refuse_constant(quote(text))
    return v


def _json_pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise TextError(f"duplicate key {quote(k)}")
        out[k] = v
    return out


def _depth(value, limit=MAX_DEPTH):
    """Nesting depth of parsed JSON, iteratively (a deep list must not exhaust the stack)."""
    stack = [(value, 1)]
    while stack:
        v, d = stack.pop()
        if d > limit:
            raise TextError(f"nested deeper than {limit} levels")
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)


def _check_brackets(text, limit=MAX_DEPTH):
    """Refuse deep flow nesting before the YAML scanner sees it: its time grows with the square
    of the nesting ('{' * 4000 takes about a second), the composer's depth check comes too late."""
    depth = 0
    for ch in _BRACKETS.findall(text):
        depth += 1 if ch in "[{" else -1
        if depth > limit:
            raise TextError(f"nested deeper than {limit} levels")


_BRACKETS = re.compile(r"[\[\]{}]")


def load_yaml(text, max_bytes):
    """Parse YAML ``text`` (at most ``max_bytes`` UTF-8 bytes) with the strict loader."""
    _check_size(text, max_bytes)
    _check_brackets(text)
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except TextError:
        raise
    except RecursionError:
        raise TextError(f"nested deeper than {MAX_DEPTH} levels") from None
    except yaml.YAMLError as exc:
        raise TextError(f"not valid YAML: {printable(str(exc).splitlines()[0])[:120]}") from None
    except (ValueError, TypeError, OverflowError) as exc:
        raise TextError(f"not valid YAML: {quote(str(exc))}") from None


def load_json_or_yaml(text, max_bytes):
    """A command's text: JSON when it parses as JSON, else strict YAML."""
    _check_size(text, max_bytes)
    try:
        data = json.loads(
            text, object_pairs_hook=_json_pairs, parse_constant=_refuse_constant, parse_float=_finite_float
        )
    except TextError:
        raise
    except RecursionError:
        raise TextError(f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError:
        try:
            return load_yaml(text, max_bytes)
        except TextError as exc:
            raise TextError(f"neither JSON nor YAML ({exc})") from None
    _depth(data)
    return data


def _check_size(text, max_bytes):
    if not isinstance(text, str):
        raise TextError(f"expected text, got {type(text).__name__}")
    # len() first: no copy of a 50 MB string to find that it is too long.
    if len(text) > max_bytes or len(text.encode("utf-8", "surrogatepass")) > max_bytes:
        raise TextError(f"longer than {max_bytes} bytes ({len(text)} characters)")
