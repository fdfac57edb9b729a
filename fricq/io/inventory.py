"""What a log holds: the result of ``fricq inspect`` and a starting mapping file."""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["Channel", "LogInventory"]

# Name patterns that suggest a canonical signal, most specific first.
_GUESS: dict[str, tuple[str, ...]] = {
    "t": (r"^(t|time|timestamp|stamp)$", r"^t_", r"time"),
    "thetadot": (r"thetadot|theta_dot|omega|angular_vel", r"^dtheta"),
    "xdot": (r"xdot|x_dot|cart_vel|linear_vel", r"^v$|^dq|^v_|speed|velocity"),
    "theta": (r"theta|angle|^phi|rod|pend", r"^q2$"),
    # before i and x: a goal position or an enable flag is neither command nor position
    "x_ref": (r"x_ref|xref|setpoint|set_point|^goal|_goal|^ref|reference|desired|target",),
    "enable": (r"enable|^servo_on|^armed",),
    "i": (
        r"current|^i$|^i_|command|cmd|effort",
        r"^u$|^u_|vir|volt|torque|input|^op$|^fv_|^lv_|^co$",
    ),
    "x": (r"^x$|^x_|position|^pos|cart|^qm|q_meas", r"^pv$|^ft_|^q$|^q1$|^y$"),
}
#: Names that are never the command, whatever else they match: supply readings (a servo's
#: input voltage is logged beside its PWM duty) and limits.
_NOT_COMMAND = r"input_volt|supply|^vin$|bus_volt|battery|_limit|_max$"
#: Names that are never a position reference: a target current, torque, speed or duty.
_NOT_POSITION = r"current|torque|effort|cmd|command|volt|vel|speed|pwm|duty|^i_|_i$"
_EXCLUDED = {"i": _NOT_COMMAND, "x_ref": _NOT_POSITION}
_UNIT_HINTS = {"_mm": "mm", "_deg": "deg", "_ma": "mA", "_v": "V", "_ms": "ms", "_us": "us"}


@dataclass(frozen=True, slots=True)
class Channel:
    """One column, variable or topic of a log.

    Attributes
    ----------
    name : str
        Column, variable or topic name.
    type : str
        Data type (``float64``) or message type (``sensor_msgs/msg/JointState``).
    count : int
        Samples or messages.
    rate : float
        Mean rate [Hz]; NaN when unknown (no time stamps, one sample).
    duration : float
        Time from first to last sample [s]; NaN when unknown.
    fields : tuple of str
        Numeric fields of a message type (``position[i]``, ``data``); empty for columns.
    decode : str
        Bags: ``"bulk"`` when every message has the same layout (fields gathered with NumPy),
        else ``"per message: <reason>"``; empty for other formats.
    """

    name: str
    type: str
    count: int
    rate: float = math.nan
    duration: float = math.nan
    fields: tuple[str, ...] = ()
    decode: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Return the channel as a plain dict."""
        return asdict(self)


@dataclass(frozen=True, slots=True)
class LogInventory:
    """Everything ``fricq inspect`` reports about a log.

    Attributes
    ----------
    path : str
        The log.
    format : str
        Key of :data:`fricq.io.FORMATS` that reads it.
    channels : tuple of Channel
        Columns, variables or topics.
    notes : tuple of str
        Reader remarks (sorted rows, fallbacks, missing definitions).
    topics : bool
        True when channels are topics (sources are ``TOPIC:FIELD``).
    """

    path: str
    format: str
    channels: tuple[Channel, ...]
    notes: tuple[str, ...] = ()
    topics: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the inventory as plain dicts and lists."""
        return {
            "path": self.path,
            "format": self.format,
            "channels": [c.to_dict() for c in self.channels],
            "notes": list(self.notes),
        }

    def to_text(self) -> str:
        """Return a table of the channels, one per line."""
        rows = [("name", "type", "count", "rate [Hz]", "duration [s]")]
        for c in self.channels:
            rows.append((c.name, c.type, str(c.count), _num(c.rate), _num(c.duration)))
        widths = [max(len(r[k]) for r in rows) for k in range(5)]
        lines = [f"{self.path}: {self.format}, {len(self.channels)} channel(s)"]
        for r in rows:
            lines.append("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip())
        for c in self.channels:
            if c.fields:
                lines.append(f"  {c.name} fields: {', '.join(c.fields)}")
        for c in self.channels:
            if c.decode:
                lines.append(f"  {c.name} decoding: {c.decode}")
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines)

    def sources(self) -> list[str]:
        """Return every source a mapping may name (columns, or ``TOPIC:FIELD``)."""
        if not self.topics:
            return [c.name for c in self.channels]
        out: list[str] = []
        for c in self.channels:
            for f in c.fields:
                out.extend(f"{c.name}:{g}" for g in _expand(f))
        return out

    def guess(self) -> dict[str, str]:
        """Guess a source for each canonical signal from the names (may be wrong)."""
        names = [c.name for c in self.channels]
        out: dict[str, str] = {}
        if not self.topics and "date" in names and "time" in names:
            kinds = {c.name: c.type for c in self.channels}
            if not kinds["time"].startswith(("float", "int")):
                out["t"] = "date+time"
        used: set[str] = set()
        for signal, patterns in _GUESS.items():
            if signal == "t" and (self.topics or "t" in out):
                continue
            for pattern in patterns:
                hit = next(
                    (s for s in self._candidates() if s not in used and _match(pattern, s)
                     and not (signal in _EXCLUDED and _match(_EXCLUDED[signal], s))), None
                )
                if hit is not None:
                    out[signal] = hit
                    used.add(hit)
                    break
        return out

    def _candidates(self) -> list[str]:
        srcs = self.sources()
        if self.topics:
            # JointState-like: position[0] is the cart, position[1] the rod.
            srcs = [s.replace("position[0]", "x_position[0]") for s in srcs]
        return srcs

    def suggest_mapping(self) -> str:
        """Return the text of a mapping file to start from (TOML with comments)."""
        guess = {k: v.replace("x_position[0]", "position[0]") for k, v in self.guess().items()}
        if self.topics:
            _rod_from_joint(guess, self.sources())
        lines = [
            f"# fricq mapping for {self.path} ({self.format}); check every line, then use",
            "# it with --map FILE. Sources: "
            + ("TOPIC:FIELD" if self.topics else "columns")
            + ". Guessed from names: verify!",
            "[signals]        # canonical name = source",
        ]
        for signal in ("t", "i", "x", "theta", "xdot", "thetadot", "x_ref", "enable"):
            if self.topics and signal == "t":
                continue
            if signal in guess:
                lines.append(f'{signal} = "{guess[signal]}"')
            elif signal in ("t", "i", "x"):
                lines.append(
                    f'# {signal} = "?"          # required: pick one of the sources below'
                )
            elif signal == "theta":
                lines.append('# theta = "?"      # leave out for a plain axis (no rod)')
        lines += [
            "",
            "[units]          # x: m | mm | um | counts; theta: rad | deg | counts;"
            " i: A | mA | V; t: s | ms | us | ns",
        ]
        for signal, src in guess.items():
            unit = next((u for k, u in _UNIT_HINTS.items() if src.lower().endswith(k)), None)
            if unit is not None and signal in ("t", "i", "x", "theta"):
                lines.append(f'{signal} = "{unit}"')
        lines += [
            "",
            "[options]",
            '# time = "auto"           # bags: "header" stamps, "log" time, or "auto"',
            '# theta_zero = "upright"  # or "hanging" (converted to upright = 0)',
            "# x_resolution = 1e-6     # m per count when x is in counts",
            "# x_sign = -1             # also <signal>_scale, <signal>_offset [SI]",
            "",
            "# available sources:",
        ]
        lines += [f"#   {s}" for s in self.sources()[:200]]
        return "\n".join(lines) + "\n"


def _rod_from_joint(guess: dict[str, str], sources: list[str]) -> None:
    """A JointState's position[1] is the rod when position[0] is the cart."""
    x = guess.get("x", "")
    if x.endswith("position[0]") and "theta" not in guess:
        rod = x[: -len("[0]")] + "[1]"
        if rod in sources:
            guess["theta"] = rod


def _expand(f: str) -> list[str]:
    """``position[i]`` lists as ``position[0]`` and ``position[1]`` (the usual cart+rod)."""
    if f.endswith("[i]"):
        return [f[:-3] + "[0]", f[:-3] + "[1]"]
    return [f]


def _match(pattern: str, source: str) -> bool:
    name = source.rsplit(":", 1)[-1] if ":" in source else source
    topic = source.split(":", 1)[0] if ":" in source else ""
    low = name.lower()
    return bool(
        re.search(pattern, low) or (topic and re.search(pattern, topic.lower().split("/")[-1]))
    )


def _num(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.6g}"
