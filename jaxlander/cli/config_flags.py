"""A settings dataclass's flags, one per field, made from the field's declaration (CleanRL's
`Args`, with the metadata saying what argparse needs):

  --NAME           the field's name with dashes (metadata "flag": another name, e.g. where
                   a flag every `train ALGO` has already takes it)
  help             metadata "help" (required), followed by the default
  the value        parsed by metadata "parse" (text -> value; raises argparse.ArgumentTypeError
                   or ValueError naming what is allowed), else from the field's type: int, float
                   (finite), bool (--NAME / --no-NAME), or one of metadata "choices"
  metavar          metadata "metavar", else N for an int, X for a float

Every flag's default is None, so a resumed run can tell the flags given from those left out
(run_args.add_run_args): `add_config_flags` returns each flag's real default, `given` the values
of the flags given, `build` the config they make. With presets, the real default is the preset's
(the help quotes each one's). A new field of the dataclass is a new flag: nothing here names a
field.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import typing

from jaxlander.arguments import float_range
from jaxlander.cli.errors import UsageError


def flag(f: dataclasses.Field) -> str:
    return f.metadata.get("flag", "--" + f.name.replace("_", "-"))


def dest(f: dataclasses.Field) -> str:
    """The attribute of the parsed arguments (and the key of run.json's settings)."""
    return flag(f).removeprefix("--").replace("-", "_")


def settings_fields(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.init]


def _default(f: dataclasses.Field):
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def shown(value) -> str:
    """A default as it would be typed."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, tuple):
        return ",".join(map(str, value))
    if isinstance(value, dict):
        return json.dumps(value)
    return str(value)


def _an_int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an int, got {text!r}") from None


def _refusing(parse):
    """`parse` as an argparse type: its ValueError becomes the one-line error argparse prints."""

    def run(text: str):
        try:
            return parse(text)
        except argparse.ArgumentTypeError:
            raise
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return run


def _value_options(cls, f: dataclasses.Field, tp) -> dict:
    """add_argument's options that parse the field's value."""
    meta = f.metadata
    if "parse" in meta:
        return {"type": _refusing(meta["parse"]), "metavar": meta.get("metavar")}
    if "choices" in meta:
        return {"choices": tuple(meta["choices"]), "metavar": meta.get("metavar")}
    if tp is bool:
        return {"action": argparse.BooleanOptionalAction}
    if tp is int:
        return {"type": _an_int, "metavar": meta.get("metavar", "N")}
    if tp is float:
        return {"type": float_range(), "metavar": meta.get("metavar", "X")}
    raise TypeError(
        f"{cls.__name__}.{f.name} ({tp}): declare how its flag parses a value, "
        f"metadata={{'parse': ...}} or {{'choices': ...}}"
    )


def _default_text(f: dataclasses.Field, presets: dict | None) -> str:
    if presets is None:
        return f"default {shown(_default(f))}"
    values = {name: shown(getattr(p, f.name)) for name, p in presets.items()}
    if len(set(values.values())) == 1:
        return f"default {next(iter(values.values()))}"
    return "default: the preset's, " + ", ".join(f"{n} {v}" for n, v in values.items())


def add_config_flags(parser, cls, presets: dict | None = None) -> dict:
    """One flag per field of dataclass `cls` on `parser` (an argparse parser or group); `presets`:
    {name: instance of cls}, whose values the flags default to. Returns {dest: real default}
    (None with presets: the preset's)."""
    hints = typing.get_type_hints(cls)
    defaults = {}
    for f in settings_fields(cls):
        if not f.metadata.get("help"):
            raise TypeError(f"{cls.__name__}.{f.name}: give its flag a help line, metadata help")
        options = {k: v for k, v in _value_options(cls, f, hints[f.name]).items() if v}
        help_text = f"{f.metadata['help']} ({_default_text(f, presets)})"
        parser.add_argument(flag(f), dest=dest(f), default=None, help=help_text, **options)
        defaults[dest(f)] = None if presets is not None else _default(f)
    return defaults


def given(args, cls) -> dict:
    """{field: value} of `cls`'s flags that hold a value (given, or filled in by fill_settings)."""
    values = {f.name: getattr(args, dest(f)) for f in settings_fields(cls)}
    return {name: v for name, v in values.items() if v is not None}


def build(base, args, cls):
    """`base` (a `cls`: the defaults or a preset) with the values of the flags given; a value the
    dataclass refuses is a UsageError naming its flag (the one whose value alone is refused), or,
    if only the values together are refused, the dataclass's message."""
    values = given(args, cls)
    try:
        return dataclasses.replace(base, **values)
    except ValueError as exc:
        together = str(exc)
    flags = {f.name: flag(f) for f in settings_fields(cls)}
    for name, value in values.items():
        try:
            dataclasses.replace(base, **{name: value})
        except ValueError as exc:
            raise UsageError(f"argument {flags[name]}: {exc}") from None
    raise UsageError(together)
