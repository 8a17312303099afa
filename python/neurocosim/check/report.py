"""The reports of `neurocosim check`: a text line per case, JUnit XML for CI, report.json."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import List

from lxml import etree

from .results import CaseResult, FmuReport, Status

NAME_WIDTH = 21


def case_line(result: CaseResult, verbose: bool = False) -> str:
    line = f"  {result.status.value:<6} {result.case:<{NAME_WIDTH}} {result.reason}  ({result.seconds:.1f} s)"
    if verbose and len(result.findings) > 1:
        line += "".join(f"\n{'':9}{f.status.value:<5} {f.text}" for f in result.findings)
    return line


def counts(results: List[CaseResult]) -> str:
    c = Counter(r.status for r in results)
    return ", ".join(f"{c[s]} {s.value}" for s in Status if c[s])


def fmu_footer(report: FmuReport) -> str:
    return f"  {len(report.results)} cases: {counts(report.results)} in {report.seconds:.1f} s"


def total_line(reports: List[FmuReport]) -> str:
    results = [r for rep in reports for r in rep.results]
    seconds = sum(rep.seconds for rep in reports)
    fmus = f"{len(reports)} FMU{'s' if len(reports) != 1 else ''}"
    return f"{fmus}, {len(results)} cases: {counts(results)} in {seconds:.1f} s"


def _classname(report: FmuReport) -> str:
    return f"{report.path.stem}-fmi{report.fmi_version[0]}"


def write_junit(reports: List[FmuReport], path: Path) -> Path:
    """One testsuite per FMU, one testcase per case: FAIL -> failure, CRASH/HANG -> error, SKIP ->
    skipped; WARN passes with its findings in system-out."""
    root = etree.Element("testsuites", name="neurocosim check")
    totals = Counter()
    for rep in reports:
        c = Counter(r.status for r in rep.results)
        suite = etree.SubElement(root, "testsuite", name=f"{rep.path.name} (FMI {rep.fmi_version})",
                                 tests=str(len(rep.results)), failures=str(c[Status.FAIL]),
                                 errors=str(c[Status.CRASH] + c[Status.HANG]), skipped=str(c[Status.SKIP]),
                                 time=f"{rep.seconds:.3f}")
        totals.update(c)
        for r in rep.results:
            tc = etree.SubElement(suite, "testcase", classname=_classname(rep), name=r.case, time=f"{r.seconds:.3f}")
            details = "\n".join(f"{f.status.value}: {f.text}" for f in r.findings)
            text = "\n\n".join(filter(None, [details, r.log]))
            if r.status == Status.FAIL:
                etree.SubElement(tc, "failure", message=r.reason, type="FAIL").text = text
            elif r.status in (Status.CRASH, Status.HANG):
                etree.SubElement(tc, "error", message=r.reason, type=r.status.value).text = text
            elif r.status == Status.SKIP:
                etree.SubElement(tc, "skipped", message=r.reason)
            elif r.status == Status.WARN:
                etree.SubElement(tc, "system-out").text = text
    root.set("tests", str(sum(totals.values())))
    root.set("failures", str(totals[Status.FAIL]))
    root.set("errors", str(totals[Status.CRASH] + totals[Status.HANG]))
    root.set("skipped", str(totals[Status.SKIP]))
    root.set("time", f"{sum(rep.seconds for rep in reports):.3f}")
    path.parent.mkdir(parents=True, exist_ok=True)
    etree.ElementTree(root).write(str(path), pretty_print=True, xml_declaration=True, encoding="utf-8")
    return path


def write_json(reports: List[FmuReport], path: Path) -> Path:
    data = [{"fmu": str(rep.path), "fmi_version": rep.fmi_version, "model_name": rep.model_name,
             "status": rep.status.value, "seconds": rep.seconds, "cases": [r.to_json() for r in rep.results]}
            for rep in reports]
    path.write_text(json.dumps(data, indent=1))
    return path
