"""YAML loading with a safe loader and pydantic validation whose errors name file, field and value."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import pydantic
import yaml

from etsim.errors import ConfigError
from etsim.resources import data_dir

M = TypeVar("M", bound=pydantic.BaseModel)


class StrictModel(pydantic.BaseModel):
    """Base of every config model: unknown keys are errors, numbers finite, values frozen once validated."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file with ``yaml.safe_load``; a syntax error names the file and line."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"{path}{where}: invalid YAML: {getattr(err, 'problem', err)}") from err


def format_validation_error(err: pydantic.ValidationError, source: str) -> str:
    """Render a pydantic error as one line per problem: ``source: field.path: message (got value)``."""
    lines = []
    for e in err.errors():
        field = ".".join(str(part) for part in e["loc"]) or "<top level>"
        msg = e["msg"]
        got = f" (got {_short_repr(e['input'])})"
        if e["type"] == "extra_forbidden":
            msg, got = f"unknown key {e['loc'][-1]!r}", ""
        elif e["type"] == "missing":
            got = ""
        elif e["type"] == "value_error":
            msg, got = str(e["ctx"]["error"]), ""
        lines.append(f"{source}: {field}: {msg}{got}")
    return "\n".join(lines)


def _short_repr(value: Any, limit: int = 80) -> str:
    """``repr`` cut to ``limit`` characters, so an error about one field never prints a whole file."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def validate(model: type[M], data: Any, source: str) -> M:
    """Validate plain data against ``model``; raise :class:`ConfigError` naming ``source`` and the field."""
    if data is None:
        data = {}
    try:
        return model.model_validate(data)
    except pydantic.ValidationError as err:
        raise ConfigError(format_validation_error(err, source)) from None


def load_yaml_model(model: type[M], path: str | Path) -> M:
    """Read ``path`` and validate it as ``model``."""
    return validate(model, read_yaml(path), str(path))


def preset_names(kind: str) -> tuple[str, ...]:
    """The presets of the bundled ``configs/<kind>/``: its YAML files' names, sorted."""
    return tuple(sorted(p.stem for p in (data_dir("configs") / kind).glob("*.yaml")))


def load_preset(model: type[M], ref: str | Path, kind: str) -> M:
    """``ref`` as a YAML path, or the name of a preset in the bundled ``configs/<kind>/``.

    An unknown name is an error that lists the presets there.
    """
    path = Path(ref)
    if path.suffix not in (".yaml", ".yml"):
        folder = data_dir("configs") / kind
        path = folder / f"{ref}.yaml"
        if not path.is_file():
            names = ", ".join(preset_names(kind))
            raise ConfigError(f"{kind} config {str(ref)!r}: not a .yaml file nor a preset ({names})")
    return load_yaml_model(model, path)


def dump_yaml(model: pydantic.BaseModel) -> str:
    """Serialise a model to YAML that :func:`load_yaml_model` reads back to an equal model."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False, default_flow_style=None, width=110)
