"""How a generated table writes its cells: markdown rows, numbers with a true minus sign,
spreads, blends of bases, signed percentages and p-values; one form for every kind."""

from __future__ import annotations

import math
import re

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table(header: tuple[str, ...], rows: list[tuple[object, ...]]) -> str:
    """A markdown table: the header, its rule, one line per row."""
    lines = [row(*header), row(*("---" for _ in header))]
    return "\n".join([*lines, *(row(*r) for r in rows)]) + "\n"


def number(value: float | None, digits: int) -> str:
    """``value`` to ``digits`` decimals with a true minus sign; ``–`` when there is none."""
    if value is None or not math.isfinite(value):
        return "–"
    text = f"{value:.{digits}f}"
    return text.replace("-", "−") if not re.fullmatch(r"-0\.0*", text) else text[1:]


def spread(value: float | None, digits: int) -> str:
    """A spread to ``digits`` decimals, or to one significant figure where it is smaller."""
    if value is not None and 0 < abs(value) < 0.5 * 10.0**-digits:
        return f"{value:.1g}"
    return number(value, digits)


def blend(weights: dict[str, float]) -> str:
    """``0.52 seed30 + 0.23 seed10 + …``: the weights shown to two decimals, largest first;
    a single base at weight 1 by its name alone."""
    shown = sorted(((w, k) for k, w in weights.items() if round(w, 2) > 0), reverse=True)
    if len(shown) == 1 and shown[0][0] == 1.0:
        return shown[0][1]
    return " + ".join(f"{w:.2f} {k}" for w, k in shown)


def percent(value: float | None) -> str:
    """A relative change as a signed percentage to one decimal (``+4.2 %``, ``−3.1 %``,
    ``0.0 %`` where it rounds to nothing); ``–`` where there is none."""
    text = number(None if value is None else 100 * value, 1)
    if text == "–":
        return text
    return ("" if text.startswith("−") or text == "0.0" else "+") + text + " %"


def p_value(p: float | None) -> str:
    """``3 × 10⁻⁷``: a p-value to one significant figure below 0.01, to two decimals above;
    ``–`` where there is none."""
    if p is None or not math.isfinite(p):
        return "–"
    if p >= 0.01:
        return f"{p:.2f}"
    mantissa, exponent = f"{p:.0e}".split("e")
    return f"{mantissa} × 10{str(int(exponent)).translate(_SUPERSCRIPT)}"
