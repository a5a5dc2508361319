"""One schema layer for the files fin-designer reads, on msgspec (docs/robustness.md, "The schema layer").

A file format is a tree of :class:`Section` structs: every key declared with its type, unit and
plausible range (:func:`quantity`, :func:`count`), unknown keys refused, types strict.
:func:`load` converts a parsed file and turns msgspec's first error into one
:class:`~fin_designer.errors.DataFileError` naming the key as the file spells it (``[body]
mass_kg``), what it should be, what it is and, for an unknown key, the closest declared one.

A file that is a model of its own (the robot, the mount, a printer, a material) has one struct,
a :class:`Model`: the runtime object and the file format at once, checked the same way when
built in code. A flat model of a nested file declares each field's ``file="table.key"``;
:func:`nested_format` builds the file's tables from those declarations, :func:`from_nested` and
:func:`to_nested` convert.
"""

from __future__ import annotations

import contextvars
import difflib
import re
import types
import typing
from typing import Annotated, Any, TypeVar

import msgspec

from fin_designer.errors import DataFileError, FinDesignerError, InputError

T = TypeVar("T")


class Section(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A table of a file format: every key declared, nothing else accepted."""


def quantity(unit: str, *, ge: float | None = None, gt: float | None = None, le: float | None = None,
             lt: float | None = None, **where) -> Any:
    """A float key in ``unit`` (SI; "" for a ratio) with its plausible range: both ends declared,
    a ceiling (``le``/``lt``) always, and a strictly positive quantity its plausible floor
    (``ge=`` a positive number, never ``gt=0``: a density of 1e-300 is not a density). Declaring
    a key any other way fails at import, so no key can be added without its range. ``where``:
    what else the key's model reads from its declaration (e.g. ``file="body.mass_kg"``, where a
    flat runtime field sits in its nested file; see :func:`at`)."""
    if le is None and lt is None:
        raise ValueError(f"quantity in {unit!r}: declare its plausible ceiling (le= or lt=)")
    if gt is not None:
        raise ValueError(f"quantity in {unit!r}: declare a positive quantity's plausible floor as ge=FLOOR, not gt={gt}")
    if ge is None:
        raise ValueError(f"quantity in {unit!r}: declare its plausible floor (ge=)")
    return Annotated[float, msgspec.Meta(ge=ge, le=le, lt=lt, extra={"unit": unit, **where})]


def count(*, ge: int = 0, le: int, example: int | None = None, **where) -> Any:
    """A whole-number key with its range (``example``: said in the message, e.g. 5 segments)."""
    extra = ({"example": example} if example is not None else {}) | where
    return Annotated[int, msgspec.Meta(ge=ge, le=le, extra=extra or None)]


def at(tp, **where) -> Any:
    """A key of type ``tp`` with ``where`` in its declaration (as for :func:`quantity`)."""
    return Annotated[tp, msgspec.Meta(extra=where or None)]


def extras(model) -> dict[str, dict]:
    """Field name -> the ``extra`` of its declaration (unit, file location, ...), in field order."""
    return {name: dict(getattr(_meta(_optional(tp)), "extra", None) or {})
            for name, tp in typing.get_type_hints(model, include_extras=True).items()}


def file_keys(model) -> dict[str, str]:
    """``"table.key"`` of a nested file -> the flat field of ``model`` declared with that ``file=``."""
    return {e["file"]: name for name, e in extras(model).items() if "file" in e}


def nested_format(model, name: str, head: list, optional_tables=()) -> type[Section]:
    """The nested file format of the flat runtime ``model``, built from its fields' ``file=``
    declarations: a table per ``table.`` prefix (those of ``optional_tables`` may be left out),
    each key typed and ranged as its field, ``optional=True`` keys may be left out (then
    :func:`from_nested` leaves the field its default). ``head``: the file's own top-level keys,
    as :func:`msgspec.defstruct` fields (``schema``, ``name`` ...)."""
    hints, marks = typing.get_type_hints(model, include_extras=True), extras(model)
    tables: dict[str, list] = {}
    for where, field in file_keys(model).items():
        table, key = where.split(".")
        tp = hints[field]
        tables.setdefault(table, []).append((key, tp | None, None) if marks[field].get("optional") else (key, tp))
    config = dict(bases=(Section,), kw_only=True, frozen=True, forbid_unknown_fields=True)
    sections = [(t, msgspec.defstruct(f"_{t.title()}", keys, **config)) for t, keys in tables.items()]
    return msgspec.defstruct(name, [*head, *((t, cls | None, None) if t in optional_tables else (t, cls)
                                             for t, cls in sections)], **config)


def from_nested(parsed, model) -> dict:
    """The flat fields of ``model`` a parsed :func:`nested_format` file sets (a key or table left
    out is not among them)."""
    out = {}
    for where, field in file_keys(model).items():
        table, key = where.split(".")
        value = getattr(getattr(parsed, table), key) if getattr(parsed, table) is not None else None
        if value is not None:
            out[field] = value
    return out


def to_nested(obj, skip=lambda table, obj: False) -> dict:
    """The flat model ``obj`` in its nested file layout (tuples as lists); tables for which
    ``skip(table, obj)`` is true are left out."""
    out: dict = {}
    for where, field in file_keys(type(obj)).items():
        table, key = where.split(".")
        if not skip(table, obj):
            out.setdefault(table, {})[key] = msgspec.to_builtins(getattr(obj, field))
    return out


def spelt_as_in_file(message: str, owner: str, model) -> str:
    """``message`` with each ``"{owner} {field} "`` named as the nested file spells it (``[body] mass_kg``)."""
    for where, field in file_keys(model).items():
        table, key = where.split(".")
        message = message.replace(f"{owner} {field} ", f"[{table}] {key} ")
    return message


def _optional(tp):
    """``X | None`` -> ``X`` (anything else unchanged)."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    return args[0] if typing.get_origin(tp) in (typing.Union, types.UnionType) and len(args) == 1 else tp


def _meta(tp) -> msgspec.Meta | None:
    """The :class:`msgspec.Meta` of a declaration ``Annotated[X, Meta(...)]``, or ``None``."""
    args = typing.get_args(tp)[1:] if typing.get_origin(tp) is Annotated else ()
    return next((a for a in args if isinstance(a, msgspec.Meta)), None)


def _plain(value):
    """A numpy scalar or array as the Python numbers it holds (anything else is refused)."""
    if hasattr(value, "tolist") and hasattr(value, "shape"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a value of a file")


_CHECKING = contextvars.ContextVar("fin_designer_schema_checking", default=False)


class Model(Section):
    """A runtime model that is its own file format: built from code (``Model(a=1.0)``,
    ``msgspec.structs.replace``) it is checked exactly as a file is, against the same declared
    types and ranges, with the same one-line message (prefixed by ``__owner__``), and its
    numbers are normalised (an int for a float field becomes a float, a list a tuple). A
    subclass's cross-field checks go in :meth:`check`; its errors are ``__error__``
    (:class:`~fin_designer.errors.InputError`)."""

    __owner__: typing.ClassVar[str] = ""
    __error__: typing.ClassVar[type[Exception]] = InputError

    def __post_init__(self):
        if _CHECKING.get():  # being converted: the outermost model checks the whole tree after
            return
        data = msgspec.to_builtins(self, enc_hook=_plain)  # as a file spells it (a renamed field too)
        try:
            checked = _convert(data, type(self))
        except msgspec.ValidationError as exc:
            raise self.__error__(f"{self._owner()} {describe(str(exc), type(self), data)}") from None
        for name in self.__struct_fields__:
            msgspec.structs.force_setattr(self, name, getattr(checked, name))
        _check_tree(self)

    def _owner(self) -> str:
        """How a message names this model (``robot``, ``printer 'j750'``)."""
        return self.__owner__ or type(self).__name__

    def check(self) -> None:
        """Cross-field checks (a subclass's); the fields are already checked one by one."""


_AT = re.compile(r" - at `\$(?P<path>[^`]*)`$")
_UNKNOWN = re.compile(r"^Object contains unknown field `(?P<name>[^`]+)`")
_MISSING = re.compile(r"^Object missing required field `(?P<name>[^`]+)`")
_EXPECTED = re.compile(r"^Expected `(?P<type>[^`]+)`(?P<rest>.*)$")
_ENUM = re.compile(r"^Invalid enum value (?P<value>.*)$")
_TYPES = {"float": "a number", "int": "a whole number", "bool": "true or false", "str": "text",
          "object": "a table", "array": "a list", "null": "null"}


def _parts(path: str) -> list[str | int]:
    """``.body.mass_kg[2]`` -> ["body", "mass_kg", 2]."""
    return [name if name else int(index) if index else key
            for name, index, key in re.findall(r"\.([^.\[]+)|\[(\d+)\]|\[(\.\.\.)\]", path)]


def _which_key(data, parts, kind: str):
    """msgspec names a bad value of an open table ``[...]``: find its key (the first value that is
    not of ``kind``)."""
    container = _value_at(data, parts[:-1])
    if not isinstance(container, dict):
        return parts
    for k, v in container.items():
        ok = {"float": isinstance(v, (int, float)) and not isinstance(v, bool),
              "int": isinstance(v, int) and not isinstance(v, bool), "str": isinstance(v, str),
              "bool": isinstance(v, bool)}.get(kind, True)
        if not ok:
            return [*parts[:-1], k]
    return parts[:-1]


def _table(parts: list[str | int]) -> str:
    """A table as the file spells it: ``body``, ``solutions #2.predicted`` (entries counted from 1)."""
    text = ""
    for p in parts:
        text += f" #{p + 1}" if isinstance(p, int) else (f".{p}" if text else str(p))
    return text


def _spell(parts: list[str | int]) -> str:
    """How the file spells a location: ``[body] mass_kg``, ``[body]``, ``name``, ``[solutions #2] name``."""
    if not parts:
        return "the file"
    if isinstance(parts[-1], int):
        return f"[{_table(parts)}]"
    if len(parts) == 1:
        return str(parts[0])
    return f"[{_table(parts[:-1])}] {parts[-1]}"


def _model_at(model, parts: list[str | int]):
    """The struct type at a location (for the did-you-mean), or ``None``."""
    current = model
    for p in parts:
        current = _unwrap(current)
        if isinstance(p, int):
            args = typing.get_args(current)
            current = args[0] if args else None
            continue
        if not (isinstance(current, type) and issubclass(current, msgspec.Struct)):
            return None
        current = typing.get_type_hints(current, include_extras=True).get(p)
    current = _unwrap(current)
    return current if isinstance(current, type) and issubclass(current, msgspec.Struct) else None


def _unwrap(tp):
    """``Annotated[X, ...]`` and ``X | None`` -> ``X``."""
    inner = typing.get_args(tp)[0] if typing.get_origin(tp) is Annotated else _optional(tp)
    return tp if inner is tp else _unwrap(inner)


def _meta_of(model, parts: list[str | int]) -> msgspec.Meta | None:
    """The declaration of the key at ``parts`` (not of an optional one: ``X | None``)."""
    owner = _model_at(model, parts[:-1]) if parts and isinstance(parts[-1], str) else None
    return _meta(typing.get_type_hints(owner, include_extras=True).get(parts[-1])) if owner is not None else None


def _value_at(data, parts):
    for p in parts:
        try:
            data = data[p]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def describe(message: str, model, data) -> str:
    """msgspec's error -> the one line a user reads (see the module docstring)."""
    at = _AT.search(message)
    parts = _parts(at.group("path")) if at else []
    head = message[:at.start()] if at else message
    m = _UNKNOWN.match(head)
    if m:
        name = m.group("name")
        owner = _model_at(model, parts)
        known = list(getattr(owner, "__struct_encode_fields__", ()))  # as the file spells them
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        section = isinstance(_value_at(data, [*parts, name]), dict)
        if section:
            what = f"unknown section [{_table([*parts, name])}]"
        else:
            what = f"unknown key {name}" + (f" in [{_table(parts)}]" if parts else "")
        spelt = [f"[{_table([*parts, k])}]" if section else repr(k) for k in close or known]
        hint = f"did you mean {spelt[0]}?" if close else f"known: {', '.join(spelt) or 'none'}"
        return f"{what}; {hint} (a misspelt key would be ignored, so it is refused)"
    m = _MISSING.match(head)
    if m:
        return f"missing {_spell([*parts, m.group('name')])}"
    m = _ENUM.match(head)
    if m:
        owner = _model_at(model, parts[:-1])
        tp = _unwrap(typing.get_type_hints(owner).get(parts[-1])) if owner is not None and parts else None
        choices = ", ".join(map(str, typing.get_args(tp))) if typing.get_origin(tp) is typing.Literal else ""
        return f"{_spell(parts)} must be one of {choices or 'the declared values'}, got {m.group('value')}"
    m = _EXPECTED.match(head)
    if m:
        kind = m.group("type")
        if parts and parts[-1] == "...":
            parts = _which_key(data, parts, kind)
        key, got, rest = _spell(parts), f"got {_value_at(data, parts)!r}", m.group("rest").strip()
        meta = _meta_of(model, parts)
        extra = (meta.extra or {}) if meta is not None else {}
        if rest.startswith(","):  # a wrong type ("got `bool`"): the type, a whole number's least value
            want = " or ".join(_TYPES.get(k, k) for k in kind.split(" | "))  # "float | null": a number or null
            least = f" >= {meta.ge:g}" if kind == "int" and meta is not None and meta.ge is not None else ""
            example = f" (e.g. {extra['example']})" if "example" in extra else ""
            plain = "; write a plain decimal number" if kind == "float" else ""
            return f"{key} must be {want}{least}{example}, {got}{plain}"
        if extra.get("want"):
            return f"{key} must be {extra['want']}, {got}"
        if rest.startswith("of length >= "):  # a list that may not be empty (allowed_core_layers)
            n = rest.split()[3].rstrip(",")
            return f"{key} must have at least {n} value{'s' if n != '1' else ''}, {got}"
        if rest.startswith("of length"):  # a fixed-length list (tray_size_m: 3 numbers)
            return f"{key} must be a list of {rest.split()[2].rstrip(',')} numbers, {got}"
        bound, _, number = rest.partition(" ")  # a broken constraint ("<= 50"): the plausible range and its unit
        limit = {"<=": "at most", ">=": "at least", "<": "less than", ">": "more than"}.get(bound, bound)
        if limit == "more than" and number in ("0", "0.0"):
            limit, number = "positive", ""
        unit = f" ({extra['unit']})" if extra.get("unit") else ""
        return f"{key} must be {limit}{(' ' + number) if number else ''}{unit}, {got}"
    return f"{_spell(parts)}: {head}"


def _check_tree(obj) -> None:
    """:meth:`Model.check` of ``obj`` and of every model inside it (fields, tuples of them)."""
    if isinstance(obj, Model):
        obj.check()
        for name in obj.__struct_fields__:
            _check_tree(getattr(obj, name))
    elif isinstance(obj, (tuple, list)):
        for item in obj:
            _check_tree(item)


def _convert(data, model: type[T]) -> T:
    """``data`` as ``model`` (strict), no :class:`Model` in it checking itself while msgspec builds
    it (the caller checks the finished tree once)."""
    token = _CHECKING.set(True)
    try:
        return msgspec.convert(data, model, strict=True)
    finally:
        _CHECKING.reset(token)


def load(path, data: dict, model: type[T], fix: str = "", missing: str = "{text}") -> T:
    """``data`` (a parsed file) as ``model``; any mismatch (the one line :func:`describe` makes of
    it), or a :class:`Model`'s cross-field check failing, is one :class:`DataFileError` on ``path``
    (``fix``: what to do about a missing key, after a semicolon; ``missing``: how to frame that
    message, e.g. ``"incomplete printer ({text})"``; ``{name}`` is the key alone)."""
    try:
        out = _convert(data, model)
    except msgspec.ValidationError as exc:
        text = describe(str(exc), model, data)
        if text.startswith("missing "):
            text = missing.format(text=text, name=text[len("missing "):]) + (f"; {fix}" if fix else "")
        raise DataFileError(path, text) from None
    try:
        _check_tree(out)
    except FinDesignerError as exc:
        raise DataFileError(path, str(exc)) from None
    return out
