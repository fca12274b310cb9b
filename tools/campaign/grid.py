"""What a sweep varies: ``--set KEY=V1,V2`` axes (a Cartesian grid), ``--vary
KEY=uniform:LO:HI|normal:MU:SD|choice:A|B`` distributions drawn ``--samples`` times, and
the ``--threshold METRIC<VALUE`` test. Parsing only; every error is a ``SweepError``
naming the flag and the value, raised before any case runs."""

from __future__ import annotations

import math
import operator
import re
import tomllib
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

METRICS = ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction")
#: the same figures from the simulator's truth (``summary.json`` ``truth``), reported beside them
TRUTH_METRICS = ("truth_miac_x_m", "truth_miac_y_m", "truth_steady_max_error_m")
#: how each case was flown (``tools.flight``; ``admissible`` 1 or 0): columns of results.csv
FLIGHT_METRICS = ("max_abs_r_radps", "yaw_rate_demand_p99_radps", "yaw_at_limit_fraction", "reversals_per_s",
                  "energy_Wh", "admissible")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_OPS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}


class SweepError(ValueError):
    """A sweep that cannot run: one line naming the flag or key (exit code 2)."""


def parse_value(text: str, flag: str) -> Any:
    """A TOML scalar (``300``, ``2.5``, ``true``, ``"x"``) or, failing that, a bare string."""
    text = text.strip()
    if not text:
        raise SweepError(f"{flag}: empty value")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    if not isinstance(value, (bool, int, float, str)):
        raise SweepError(f"{flag}: {text!r} is not a number, true/false or a string")
    return value


def check_key(key: str, flag: str) -> str:
    if not _KEY.match(key):
        raise SweepError(f"{flag}: {key!r} is not a dotted key (e.g. trajectory.radius_m)")
    if key in ("controller.type", "name"):
        raise SweepError(f"{flag}: {key} cannot be swept" + (" (use --controller)" if key == "controller.type" else ""))
    return key


def _split(text: str, flag: str) -> tuple[str, str]:
    key, sep, rest = text.partition("=")
    if not sep:
        raise SweepError(f"{flag}: expected KEY=..., got {text!r}")
    return check_key(key.strip(), flag), rest


@dataclass(frozen=True)
class Axis:
    """One ``--set`` key and its values (one grid dimension)."""

    key: str
    values: tuple

    @classmethod
    def parse(cls, text: str) -> "Axis":
        key, rest = _split(text, "--set")
        span = re.fullmatch(r"\s*(\d+)\.\.(\d+)\s*", rest)
        if span:                               # A..B: the integers A to B
            a, b = int(span.group(1)), int(span.group(2))
            if b < a:
                raise SweepError(f"--set {key}: empty range {rest.strip()!r}")
            return cls(key, tuple(range(a, b + 1)))
        values = tuple(parse_value(v, f"--set {key}") for v in rest.split(",")) if rest.strip() else ()
        if not values:
            raise SweepError(f"--set {key}: empty grid (no values)")
        if len(set(map(repr, values))) != len(values):
            raise SweepError(f"--set {key}: a value is repeated in {rest!r}")
        return cls(key, values)


@dataclass(frozen=True)
class Distribution:
    """One ``--vary`` key: ``uniform:LO:HI``, ``normal:MU:SD`` or ``choice:A|B|...``."""

    key: str
    kind: str
    params: tuple

    @classmethod
    def parse(cls, text: str) -> "Distribution":
        key, spec = _split(text, "--vary")
        flag = f"--vary {key}"
        kind, _, rest = spec.partition(":")
        if kind == "choice":
            values = tuple(parse_value(v, flag) for v in rest.split("|")) if rest.strip() else ()
            if not values:
                raise SweepError(f"{flag}: choice needs at least one value (choice:A|B)")
            return cls(key, kind, values)
        if kind in ("uniform", "normal"):
            parts = rest.split(":")
            try:
                a, b = (float(p) for p in parts) if len(parts) == 2 else (math.nan, math.nan)
            except ValueError:
                a = b = math.nan
            if not (math.isfinite(a) and math.isfinite(b)):
                raise SweepError(f"{flag}: {kind} needs two finite numbers ({kind}:{'LO:HI' if kind == 'uniform' else 'MU:SD'}), got {spec!r}")
            if kind == "uniform" and not a < b:
                raise SweepError(f"{flag}: uniform needs LO < HI, got {spec!r}")
            if kind == "normal" and not b > 0:
                raise SweepError(f"{flag}: normal needs SD > 0, got {spec!r}")
            return cls(key, kind, (a, b))
        raise SweepError(f"{flag}: bad distribution {spec!r} (uniform:LO:HI, normal:MU:SD or choice:A|B)")

    def spec(self) -> str:
        if self.kind == "choice":
            return "choice:" + "|".join(map(str, self.params))
        return f"{self.kind}:{self.params[0]!r}:{self.params[1]!r}"

    def draw(self, seed: int, n: int) -> list:
        """``n`` draws from this key's own stream of ``seed`` (adding a key changes no other)."""
        rng = stream(seed, self.key)
        if self.kind == "uniform":
            return rng.uniform(self.params[0], self.params[1], n).tolist()
        if self.kind == "normal":
            return rng.normal(self.params[0], self.params[1], n).tolist()
        return [self.params[i] for i in rng.integers(0, len(self.params), n)]


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of one named quantity of a sweep seeded ``seed``."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def environment_seeds(seed: int, n: int) -> list[int]:
    """One environment seed per Monte Carlo sample."""
    return [int(s) for s in stream(seed, "seed").integers(0, 2**31 - 1, n)]


@dataclass(frozen=True)
class Threshold:
    """``METRIC<VALUE`` (or ``<=``, ``>``, ``>=``): what a case must meet."""

    metric: str
    op: str
    value: float

    @classmethod
    def parse(cls, text: str) -> "Threshold":
        for op in _OPS:  # two-character operators first
            metric, sep, value = text.partition(op)
            if sep:
                break
        else:
            raise SweepError(f"--threshold: expected METRIC<VALUE, got {text!r}")
        metric = metric.strip()
        if metric not in METRICS:
            raise SweepError(f"--threshold: unknown metric {metric!r} (one of {', '.join(METRICS)})")
        try:
            val = float(value)
        except ValueError:
            val = math.nan
        if not math.isfinite(val):
            raise SweepError(f"--threshold: {value.strip()!r} is not a finite number")
        return cls(metric, op, val)

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.value:g}"

    def met(self, row: dict) -> bool:
        v = row.get(self.metric)
        return row.get("status") == "ok" and v is not None and math.isfinite(v) and _OPS[self.op](v, self.value)
