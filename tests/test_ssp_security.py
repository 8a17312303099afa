"""neurocosim.ssp refuses hostile input: entity expansion, external entities, zip slip, absolute
paths, symlinks, zip bombs, references that leave the SSP - each with a clear message and
without writing or reading anything it should not."""
from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path

import pytest

from neurocosim.ssp import (ArchiveTooLargeError, ParameterBinding, UnsafeArchiveError,
                            UnsafeXMLError, check_archive, pack_ssp, read_ssp, read_ssv,
                            unpack_ssp, validate_ssp)
from neurocosim.ssp.xml_safe import parse_xml

from test_ssp_support import column_system, hp_fmu_path, lab_fmu_path, save  # noqa: F401

SSD_HEAD = ('<ssd:SystemStructureDescription '
            'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" '
            'name="{name}">\n  <ssd:System name="s"/>\n</ssd:SystemStructureDescription>\n')

BILLION_LAUGHS = """<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE lolz [
  <!ENTITY lol "lol">
  <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
  <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
  <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
  <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
  <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
  <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
  <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
  <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
  <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
"""

XXE = """<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE ssd [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
"""


def _ssd_dir(tmp_path: Path, text: str) -> Path:
    d = tmp_path / "ssp"
    d.mkdir()
    (d / "SystemStructure.ssd").write_text(text)
    return d


# ---- XML ---------------------------------------------------------------------------------------

def test_billion_laughs_in_ssd_is_refused(tmp_path):
    text = BILLION_LAUGHS + SSD_HEAD.format(name="&lol9;")
    d = _ssd_dir(tmp_path, text)
    with pytest.raises(UnsafeXMLError) as exc:
        read_ssp(d)
    assert str(exc.value) == ("SystemStructure.ssd, line 2: DOCTYPE declaration refused: SSP files "
                              "must not contain a DOCTYPE or entity declarations (entity expansion "
                              "and external entities are not allowed)")
    problems = validate_ssp(d)
    assert len(problems) == 1 and isinstance(problems[0], UnsafeXMLError)


def test_billion_laughs_in_ssv_is_refused(tmp_path, lab_fmu_path, hp_fmu_path):
    sd = column_system()
    sd.system.elements[0].parameter_bindings = [ParameterBinding(source="resources/lab.ssv")]
    d = save(sd, tmp_path / "x", {"resources/LabColumn.fmu": lab_fmu_path,
                                  "resources/HighPurityColumn.fmu": hp_fmu_path})
    (d / "resources" / "lab.ssv").write_text(
        BILLION_LAUGHS + '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
        'SystemStructureParameterValues" version="1.0" name="&lol9;"><ssv:Parameters/>'
        '</ssv:ParameterSet>\n')
    with pytest.raises(UnsafeXMLError, match=r"^resources/lab.ssv, line 2: DOCTYPE declaration "
                                             r"refused"):
        read_ssp(d)
    # also when the .ssv is read on its own
    with pytest.raises(UnsafeXMLError, match="DOCTYPE declaration refused"):
        read_ssv(d / "resources" / "lab.ssv")


def test_external_entity_is_not_resolved(tmp_path):
    text = XXE + SSD_HEAD.format(name="&secret;")
    d = _ssd_dir(tmp_path, text)
    with pytest.raises(UnsafeXMLError, match="DOCTYPE declaration refused") as exc:
        read_ssp(d)
    assert "root:" not in str(exc.value)
    # past the byte scan too (UTF-16 hides the markup from it): the parsed document is refused,
    # and the entity was never resolved
    data = (XXE.replace('encoding="UTF-8"', 'encoding="UTF-16"')
            + "<ssd>&secret;</ssd>\n").encode("utf-16")
    from neurocosim.ssp import xml_safe
    orig = xml_safe._decoded_head
    try:
        xml_safe._decoded_head = lambda b: b""          # disable the first line of defence
        with pytest.raises(UnsafeXMLError, match="DOCTYPE refused") as exc2:
            parse_xml(data, "x.ssd")
    finally:
        xml_safe._decoded_head = orig
    assert "root:" not in str(exc2.value)
    with pytest.raises(UnsafeXMLError, match="DOCTYPE declaration refused"):
        parse_xml(data, "x.ssd")                        # the scan reads UTF-16 as well


def test_external_dtd_is_refused_without_network(tmp_path):
    text = ('<?xml version="1.0"?>\n<!DOCTYPE x SYSTEM "http://example.invalid/ssd.dtd">\n'
            + SSD_HEAD.format(name="n"))
    with pytest.raises(UnsafeXMLError, match="line 2: DOCTYPE declaration refused"):
        read_ssp(_ssd_dir(tmp_path, text))


# ---- archives ----------------------------------------------------------------------------------

def _zip(path: Path, entries, symlink: str = None) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_HEAD.format(name="ok"))
        for name, data in entries:
            zf.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.create_system = 3
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, "/etc/passwd")
    return path


@pytest.mark.parametrize("name, reason", [
    ("../evil", "'..' component (path traversal, 'zip slip')"),
    ("resources/../../evil", "'..' component (path traversal, 'zip slip')"),
    ("/tmp/evil", "absolute path"),
    ("C:/evil", "absolute path"),
    ("..\\evil", "backslash in the name (a Windows path separator could leave the target "
                  "directory)"),
])
def test_unsafe_entry_names_are_refused(tmp_path, name, reason):
    ssp = _zip(tmp_path / "bad.ssp", [("resources/ok.txt", "ok"), (name, "evil")])
    target = tmp_path / "out" / "x"
    with pytest.raises(UnsafeArchiveError) as exc:
        unpack_ssp(ssp, target)
    assert str(exc.value) == f"{ssp}: entry {name!r} refused: {reason}"
    assert not target.exists()                       # nothing written, not even the good entries
    assert not (tmp_path / "out" / "evil").exists() and not Path("/tmp/evil").exists()
    with pytest.raises(UnsafeArchiveError, match="refused"):
        read_ssp(ssp)
    assert isinstance(validate_ssp(ssp)[0], UnsafeArchiveError)


def test_symlink_entry_is_refused(tmp_path):
    ssp = _zip(tmp_path / "link.ssp", [], symlink="resources/passwd")
    with pytest.raises(UnsafeArchiveError,
                       match=r"entry 'resources/passwd' refused: symbolic link$"):
        unpack_ssp(ssp, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_duplicate_entry_is_refused(tmp_path):
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                 # zipfile warns about the duplicate
        ssp = _zip(tmp_path / "dup.ssp", [("a.txt", "1"), ("a.txt", "2")])
    with pytest.raises(UnsafeArchiveError, match="entry 'a.txt' refused: duplicate name"):
        unpack_ssp(ssp, tmp_path / "out")


def test_zip_bomb_is_refused_before_extraction(tmp_path):
    ssp = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", SSD_HEAD.format(name="ok"))
        zf.writestr("resources/zeros.bin", b"\0" * (16 << 20))      # 16 MiB -> ~16 kB
    assert ssp.stat().st_size < 100_000
    with pytest.raises(ArchiveTooLargeError) as exc:
        unpack_ssp(ssp, tmp_path / "out", max_size=8 << 20)
    assert "unpacks to more than 8388608 bytes" in str(exc.value)
    assert "possible zip bomb" in str(exc.value)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ArchiveTooLargeError):
        read_ssp(ssp, max_size=8 << 20)
    # the default limit (1 GiB) lets it through
    unpack_ssp(ssp, tmp_path / "ok")
    assert (tmp_path / "ok" / "resources" / "zeros.bin").stat().st_size == 16 << 20


def test_entry_count_limit(tmp_path):
    ssp = _zip(tmp_path / "many.ssp", [(f"r/{i}", "") for i in range(20)])
    with pytest.raises(ArchiveTooLargeError, match="21 entries, more than the 10 allowed"):
        check_archive(ssp, max_entries=10)


def test_unpack_does_not_follow_a_planted_symlink(tmp_path):
    ssp = _zip(tmp_path / "x.ssp", [("resources/a.txt", "data")])
    target = tmp_path / "out"
    target.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    os.symlink(outside, target / "resources")
    with pytest.raises(UnsafeArchiveError, match="symbolic link"):
        unpack_ssp(ssp, target)
    assert not (outside / "a.txt").exists()


def test_pack_refuses_symlinks_and_needs_an_ssd(tmp_path):
    d = tmp_path / "d"
    (d / "resources").mkdir(parents=True)
    with pytest.raises(UnsafeArchiveError, match="SystemStructure.ssd is missing"):
        pack_ssp(d, tmp_path / "x.ssp")
    (d / "SystemStructure.ssd").write_text(SSD_HEAD.format(name="ok"))
    os.symlink("/etc/passwd", d / "resources" / "passwd")
    with pytest.raises(UnsafeArchiveError, match="symbolic link 'resources/passwd' refused"):
        pack_ssp(d, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


@pytest.mark.parametrize("source, message", [
    ("../LabColumn.fmu", "URI '../LabColumn.fmu' refused: it points outside the SSP"),
    ("/etc/passwd", "URI '/etc/passwd' refused: a reference inside an SSP must be a relative path within it"),
    ("file:///etc/passwd", "URI 'file:///etc/passwd' refused: a reference inside an SSP must be a relative path within it"),
    ("http://example.invalid/x.fmu", "URI 'http://example.invalid/x.fmu': only relative references and file: URIs are supported (no network access)"),
])
def test_references_must_stay_inside_the_ssp(tmp_path, lab_fmu_path, hp_fmu_path, source, message):
    sd = column_system(lab=source)
    ssp = save(sd, tmp_path / "x.ssp", {"resources/HighPurityColumn.fmu": hp_fmu_path})
    (tmp_path / "LabColumn.fmu").write_bytes(lab_fmu_path.read_bytes())   # the bait next to it
    problems = [p for p in validate_ssp(ssp) if p.severity == "error"]
    assert [str(p) for p in problems] == [f"x.ssp!/SystemStructure.ssd, line 5: Component 'lab': {message}"]


def test_ssv_reference_must_stay_inside_the_ssp(tmp_path, lab_fmu_path, hp_fmu_path):
    sd = column_system()
    sd.system.elements[0].parameter_bindings = [ParameterBinding(source="../../lab.ssv")]
    d = save(sd, tmp_path / "x", {"resources/LabColumn.fmu": lab_fmu_path,
                                  "resources/HighPurityColumn.fmu": hp_fmu_path})
    with pytest.raises(UnsafeArchiveError, match="URI '../../lab.ssv' refused: it points outside"):
        read_ssp(d)
