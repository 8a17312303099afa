"""What a check reports: the status of a case, its findings, the options of a run."""
from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional


class Status(str, enum.Enum):
    PASS = "PASS"
    SKIP = "SKIP"      # not applicable (no inputs, no FMU state, ...)
    WARN = "WARN"      # legal but doubtful (a refusal without a log message, a silent clamp, ...)
    FAIL = "FAIL"      # an FMI rule or a safe-use rule broken (NaN accepted silently, leak, ...)
    CRASH = "CRASH"    # the child process died (signal, abort, exit inside the FMU)
    HANG = "HANG"      # the case did not finish within the timeout

    @property
    def rank(self) -> int:
        return list(Status).index(self)

    @property
    def bad(self) -> bool:
        """Makes `neurocosim check` exit 1."""
        return self in (Status.FAIL, Status.CRASH, Status.HANG)


def worst(statuses) -> Status:
    return max(statuses, key=lambda s: s.rank, default=Status.PASS)


@dataclass
class Finding:
    status: Status
    text: str


@dataclass
class CaseResult:
    case: str
    status: Status
    reason: str
    seconds: float = 0.0
    findings: List[Finding] = field(default_factory=list)
    metrics: Dict[str, float] = field(default_factory=dict)
    log: str = ""                      # the FMU's last messages and the child's output tail

    def to_json(self) -> dict:
        d = asdict(self)
        d["status"] = self.status.value
        d["findings"] = [{"status": f.status.value, "text": f.text} for f in self.findings]
        return d

    @classmethod
    def from_json(cls, d: dict) -> "CaseResult":
        return cls(case=d["case"], status=Status(d["status"]), reason=d["reason"],
                   seconds=d.get("seconds", 0.0),
                   findings=[Finding(Status(f["status"]), f["text"]) for f in d.get("findings", [])],
                   metrics=d.get("metrics", {}), log=d.get("log", ""))


@dataclass
class FmuReport:
    path: Path
    fmi_version: str
    model_name: str
    results: List[CaseResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def status(self) -> Status:
        return worst(r.status for r in self.results)


@dataclass
class CheckOptions:
    steps: int = 2000                  # doSteps of the memory case's long run
    timeout: float = 60.0              # seconds per case (valgrind: VALGRIND_SLOWDOWN times more)
    step_size: Optional[float] = None  # default: defaultExperiment stepSize, else (stop - start) / 500
    only: Optional[List[str]] = None   # case names (default: all but valgrind, which --valgrind adds)
    skip: List[str] = field(default_factory=list)
    valgrind: bool = False
    leak_limit: int = 1 << 20          # bytes of heap growth over the long run that make it FAIL
    out: Optional[Path] = None         # per-case logs, report.json, the compiled valgrind host
    jobs: int = 1                      # cases run in parallel


class UsageError(Exception):
    """A user error: one line on stderr, exit status 2."""
