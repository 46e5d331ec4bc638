"""The value types and the base table of the run-file schema (pydantic): strict, finite, with
unknown keys refused and the closest known names suggested."""

from __future__ import annotations

import difflib
import json
import math
import re
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(ge=1)]


def location(loc: tuple) -> str:
    """A pydantic error location as a TOML file spells it: ``events[0].time``,
    ``limits."rotor.y_*"``; a key that is not a plain name is quoted with its escapes (a newline
    in a key stays one line)."""
    parts: list[str] = []
    for p in loc:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        else:
            key = str(p) if re.fullmatch(r"[A-Za-z0-9_-]+", str(p)) else json.dumps(str(p), ensure_ascii=False)
            parts.append(("." if parts else "") + key)
    return "".join(parts)


def _target(s: str) -> str:
    inst, _, var = s.partition(".")
    if not inst or not var:
        raise ValueError(f"must be 'instance.variable', got {s!r}")
    return s


def _scalar(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"must be a finite number, got {v!r}")
    if not isinstance(v, (bool, int, float, str)):
        raise ValueError(f"must be a number, true/false or a string, got {v!r}")
    return v


def _identifier(s: str) -> str:
    if not s.isidentifier():
        raise ValueError(f"must be a name such as 'rest', 'settle' or 'levitated', got {s!r}")
    return s


Target = Annotated[str, AfterValidator(_target)]
Scalar = Annotated[Any, AfterValidator(_scalar)]


class Table(BaseModel):
    """A TOML table: strict types, unknown keys refused with the closest known ones."""

    model_config = ConfigDict(
        strict=True, extra="forbid", frozen=True, populate_by_name=True, use_attribute_docstrings=True
    )

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, d: Any) -> Any:
        if isinstance(d, dict):
            known = [f.alias or n for n, f in cls.model_fields.items()]
            for key in d:
                if key not in known:
                    close = difflib.get_close_matches(str(key), known, n=2, cutoff=0.6)
                    hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
                    raise ValueError(f"unknown key {key!r} ({hint}known: {', '.join(sorted(known))})")
        return d


class Timed(Table):
    """What every event has: where it acts and when [s]."""

    target: Target
    """The input it acts on, as ``instance.variable`` (a tunable parameter for ``parameter``)."""
    time: Finite
    """[s] When it starts: from the first communication point at or after it."""
