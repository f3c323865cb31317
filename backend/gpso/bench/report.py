"""The report's pieces: a section (a title, a markdown table and notes), the machine it ran on,
the hypervisor's steal time, and the sections of an earlier report kept when a run is partial."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from rich.table import Table

from gpso.core.types import Preset

__all__ = [
    "MARK",
    "ORDER",
    "REPORT",
    "Section",
    "cpu_ticks",
    "existing_sections",
    "joined",
    "machine",
    "seconds",
    "section_key",
    "stolen_share",
]


@dataclass
class Section:
    """One section of the report: a title, a markdown table and notes."""

    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        lines = [f"## {self.title}", ""]
        lines.append("| " + " | ".join(self.header) + " |")
        lines.append("|" + "---|" * len(self.header))
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        lines += [""] + [f"{n}" for n in self.notes] + [""]
        return "\n".join(lines)

    def table(self) -> Table:
        t = Table(title=self.title)
        for h in self.header:
            t.add_column(h)
        for r in self.rows:
            t.add_row(*r)
        return t


def joined(first: Section, second: Section) -> Section:
    """Two tables reported as one section of the report."""
    first.notes.append("\n" + second.markdown())
    return first


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores · Python {platform.python_version()} · numpy "
        f"{np.__version__} · numba {numba.__version__} · {platform.system()} "
        f"{platform.release()}"
    )


def cpu_ticks() -> tuple[int, int] | None:
    """(stolen, all) CPU ticks since boot from /proc/stat (None off Linux): on a shared virtual
    machine the hypervisor's steal time slows every timing, so each section reports its share."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7], sum(fields[:8])) if len(fields) >= 8 else None


def stolen_share(before: tuple[int, int] | None) -> str:
    after = cpu_ticks()
    if before is None or after is None or after[1] == before[1]:
        return ""
    share = (after[0] - before[0]) / (after[1] - before[1])
    return f", {share:.0%} of the CPU time taken by the hypervisor (steal)"


ORDER = ["compile", "a", "b", "c", "d", "e", "f", "field", "equilibrium", "quality"]
#: The report's sections in order: the equilibrium section once per budget.
REPORT = [*ORDER[:-1], "equilibrium-paper", ORDER[-1]]
MARK = "<!-- section: {} -->"


def section_key(key: str, equilibrium_preset: Preset) -> str:
    """Where a run of section ``key`` goes in the report: the paper budget's equilibrium
    distribution beside the quick one, not over it."""
    return "equilibrium-paper" if key == "equilibrium" and equilibrium_preset == "paper" else key


def seconds(v: float | None) -> str:
    return "—" if v is None else f"{v:.2f}"


def existing_sections(out: Path) -> dict[str, str]:
    """The sections of an earlier report, by key, so that a partial run updates only its own."""
    if not out.is_file():
        return {}
    text = out.read_text()
    found = {}
    for key in REPORT:
        mark = MARK.format(key)
        if mark in text:
            body = text.split(mark, 1)[1]
            nxt = [body.index(MARK.format(k)) for k in REPORT if MARK.format(k) in body]
            found[key] = body[: min(nxt)] if nxt else body
    return found
