"""Untrusted archives bounded (issue 20, item 3): FMUs and .ssp files that another vendor or user
wrote are extracted within limits, a corrupt one is one line naming it, a modelIdentifier that is a
path is refused, and no XML entity is expanded.

The FMUs are the tiny pythonfmu FMUs, rewritten entry by entry to carry the fault; the command
line runs in this process (``python -m orchestration.master``'s main)."""
from __future__ import annotations

import os
import re
import tempfile
import tomllib
import zipfile
from pathlib import Path

import pytest

from orchestration.master import ArchiveError, Execution, SSPError, System, read_ssp, write_ssp
from orchestration.master import archives, cli
from orchestration.master.ssp import SSD_NAME
from tiny_fmus import build_tiny_fmus, chain

ROOT = Path(__file__).resolve().parents[2]
GIB = 2 ** 30


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_archives"))


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """TMPDIR of this test alone: what an extraction leaves behind is seen there."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def rewrite(fmu: Path, dest: Path, *, model_description=None, extra: dict[str, int] | None = None) -> Path:
    """A copy of ``fmu`` at ``dest``: its modelDescription.xml through ``model_description(text)``,
    and ``extra`` entries (name -> size) of zeros, deflated (streamed: a GiB costs no memory)."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml" and model_description is not None:
                data = model_description(data.decode()).encode()
            target.writestr(info.filename, data)
        for name, size in (extra or {}).items():
            with target.open(name, "w", force_zip64=True) as entry:
                chunk = bytes(2 ** 20)
                for _ in range(size // len(chunk)):
                    entry.write(chunk)
    return dest


def files_under(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()]


def cosim(capsys, *argv) -> tuple[int, list[str]]:
    status = cli.main([str(a) for a in argv])
    return status, capsys.readouterr().err.splitlines()


# ---------------------------------------------------------------- limits

def test_the_default_limit_refuses_a_1_gib_entry_in_one_line_before_writing_it(fmus, tmp_path, private_tmp, capsys):
    """A 1 MB .ssp holding a 1 GiB entry: refused from its declared size, nothing written."""
    ssp = write_ssp(chain(fmus), tmp_path / "chain.ssp")
    bomb = rewrite(ssp, tmp_path / "bomb.ssp", extra={"resources/bomb.bin": GIB})
    assert bomb.stat().st_size < 4 * 2 ** 20
    status, lines = cosim(capsys, bomb, "--out", tmp_path / "out.csv")
    assert status == 2 and len(lines) == 1, lines
    assert f"{bomb} would extract to" in lines[0] and archives.MAX_BYTES_ENV in lines[0]
    assert files_under(private_tmp) == []


def test_an_fmu_bomb_inside_a_small_ssp_is_refused_when_the_fmu_is_extracted(fmus, tmp_path, private_tmp,
                                                                            monkeypatch, capsys):
    bomb_fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", extra={"resources/bomb.bin": 64 * 2 ** 20})
    system = chain({**fmus, "gain": bomb_fmu})
    ssp = write_ssp(system, tmp_path / "small.ssp")
    assert ssp.stat().st_size < 4 * 2 ** 20   # the FMUs, the bomb deflated
    monkeypatch.setenv(archives.MAX_BYTES_ENV, str(16 * 2 ** 20))   # the .ssp itself is within it
    status, lines = cosim(capsys, ssp, "--out", tmp_path / "out.csv")
    assert status == 2 and len(lines) == 1, lines
    assert "TinyGain.fmu would extract to" in lines[0] and "limit of 16777216" in lines[0]
    assert sum(p.stat().st_size for p in files_under(private_tmp)) < 16 * 2 ** 20


def test_the_limits_are_raised_by_the_environment(fmus, tmp_path, monkeypatch):
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", extra={"resources/data.bin": 4 * 2 ** 20})
    monkeypatch.setenv(archives.MAX_BYTES_ENV, str(2 ** 20))
    with pytest.raises(ArchiveError, match="more than the limit of 1048576"):
        archives.extract(fmu)
    monkeypatch.setenv(archives.MAX_BYTES_ENV, str(8 * 2 ** 20))
    folder = Path(archives.extract(fmu))
    assert (folder / "resources" / "data.bin").stat().st_size == 4 * 2 ** 20


def test_an_archive_of_too_many_entries_is_refused(fmus, tmp_path, monkeypatch):
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", extra={f"resources/{i}.bin": 0 for i in range(50)})
    monkeypatch.setenv(archives.MAX_ENTRIES_ENV, "40")
    with pytest.raises(ArchiveError, match=rf"holds \d+ entries, more than the limit of 40 .*{archives.MAX_ENTRIES_ENV}"):
        System().add_instance("g", fmu)


def test_a_bad_limit_in_the_environment_is_one_line_naming_it(fmus, monkeypatch):
    monkeypatch.setenv(archives.MAX_BYTES_ENV, "lots")
    with pytest.raises(ArchiveError, match=f"{archives.MAX_BYTES_ENV}='lots' is not a positive whole number"):
        archives.limits()


def test_a_header_that_lies_about_its_size_is_refused_and_nothing_beyond_it_is_written(fmus, tmp_path):
    """The central directory says 1000 bytes, the entry inflates to 8 MiB: the declared size is
    checked, and the bytes are counted while they are written."""
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", extra={"resources/liar.bin": 8 * 2 ** 20})
    data = bytearray(fmu.read_bytes())
    with zipfile.ZipFile(fmu) as archive:
        info = archive.getinfo("resources/liar.bin")
    for header, offset in ((b"PK\x01\x02", 24), (b"PK\x03\x04", 22)):   # file size, zip64 extra aside
        start = data.find(header, 0 if header == b"PK\x03\x04" else len(data) // 2)
        while start >= 0 and not data[start + (46 if header == b"PK\x01\x02" else 30):].startswith(b"resources/liar.bin"):
            start = data.find(header, start + 4)
        data[start + offset:start + offset + 4] = (1000).to_bytes(4, "little")
    fmu.write_bytes(bytes(data))
    assert info.file_size == 8 * 2 ** 20
    folder = tmp_path / "out"
    folder.mkdir()
    with pytest.raises(ArchiveError, match=r"TinyGain.fmu: the archive is corrupt \(resources/liar.bin"):
        archives.extract(fmu, folder)
    assert files_under(folder) == []


# ---------------------------------------------------------------- corrupt archives

def corrupt(path: Path, member: str) -> Path:
    """``path`` with a byte of ``member``'s stored data flipped."""
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo(member)
    data = bytearray(path.read_bytes())
    name_length = int.from_bytes(data[info.header_offset + 26:info.header_offset + 28], "little")
    extra_length = int.from_bytes(data[info.header_offset + 28:info.header_offset + 30], "little")
    start = info.header_offset + 30 + name_length + extra_length
    data[start + info.compress_size // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


def test_a_bad_crc_in_an_ssp_is_one_line_naming_the_file(fmus, tmp_path, capsys):
    ssp = write_ssp(chain(fmus), tmp_path / "chain.ssp")   # its FMUs are stored: a flipped byte is a bad CRC-32
    corrupt(ssp, "resources/TinyGain.fmu")
    status, lines = cosim(capsys, ssp, "--out", tmp_path / "out.csv")
    assert status == 2 and len(lines) == 1, lines
    assert f"cannot open {ssp}: the archive is corrupt" in lines[0] and "CRC" in lines[0]


def test_a_broken_deflate_stream_in_an_fmu_is_one_line_naming_the_fmu(fmus, tmp_path, capsys):
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", extra={"resources/data.bin": 2 ** 20})
    names = zipfile.ZipFile(fmu).namelist()
    library = next(n for n in names if n.startswith("binaries/") and n.endswith(".so"))
    corrupt(fmu, library)
    system = System()
    system.add_instance("g", fmu)   # its modelDescription is intact: the library is read when it loads
    with pytest.raises(ArchiveError, match=rf"cannot open {re.escape(str(fmu))}: the archive is corrupt \({library}"):
        with Execution(system, 0.0, 0.1) as execution:
            execution.run(0.1)


def test_a_file_that_is_no_zip_is_one_line_naming_it(tmp_path):
    fmu = tmp_path / "Nothing.fmu"
    fmu.write_bytes(b"\x00" * 100)
    with pytest.raises(ArchiveError, match=f"instance 'x': cannot open {re.escape(str(fmu))}: File is not a zip"):
        System().add_instance("x", fmu)


# ---------------------------------------------------------------- what an archive may name

@pytest.mark.parametrize("identifier", ["../../x/Evil", "sub/Evil", "..\\Evil", ".."])
def test_a_model_identifier_that_is_a_path_is_refused(fmus, tmp_path, identifier):
    def evil(text):
        return re.sub(r'modelIdentifier="[^"]*"', lambda _: f'modelIdentifier="{identifier}"', text)
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu", model_description=evil)
    with pytest.raises(ArchiveError, match=re.escape(f"the modelIdentifier {identifier!r} is not a plain file name")):
        System().add_instance("g", fmu)


PASSWD = "file:///etc/passwd"


def with_entity(text: str, root: str) -> str:
    """``text`` declaring an external entity and using it in the text of an element."""
    head, _, body = text.partition("?>")
    doctype = f'<!DOCTYPE {root} [<!ENTITY secret SYSTEM "{PASSWD}">]>'
    return f"{head}?>{doctype}{body}".replace("</fmiModelDescription>",
                                              "<VendorAnnotations><Tool name='x'>&secret;</Tool></VendorAnnotations>"
                                              "</fmiModelDescription>")


def test_an_external_entity_in_a_model_description_is_refused_not_expanded(fmus, tmp_path):
    fmu = rewrite(fmus["gain"], tmp_path / "TinyGain.fmu",
                  model_description=lambda text: with_entity(text, "fmiModelDescription"))
    with pytest.raises(ArchiveError, match="declares entities"):
        System().add_instance("g", fmu)


def test_an_external_entity_in_an_ssd_is_refused_not_expanded(fmus, tmp_path):
    ssp = write_ssp(chain(fmus), tmp_path / "chain.ssp")
    with zipfile.ZipFile(ssp) as archive:
        ssd = archive.read(SSD_NAME).decode()
    head, _, body = ssd.partition("?>")
    evil = (f'{head}?><!DOCTYPE ssd:SystemStructureDescription [<!ENTITY secret SYSTEM "{PASSWD}">]>'
            + body.replace("<ssd:Elements>", "<ssd:Annotations>&secret;</ssd:Annotations><ssd:Elements>", 1))
    bad = tmp_path / "evil.ssp"
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(bad, "w") as target:
        for info in source.infolist():
            target.writestr(info, evil if info.filename == SSD_NAME else source.read(info))
    with pytest.raises(SSPError, match="declares entities"):
        read_ssp(bad)


def test_the_parser_expands_no_entity_and_the_project_allows_no_lxml_that_would():
    """The parser of :mod:`.archives` on its own: nothing of /etc/passwd reaches the tree, even
    were the entity check gone; and lxml < 5 (which expands external entities by default, as
    fmpy parses) is not allowed."""
    document = f'<?xml version="1.0"?><!DOCTYPE a [<!ENTITY secret SYSTEM "{PASSWD}">]><a>&secret;</a>'.encode()
    with pytest.raises(ArchiveError, match="declares entities"):
        archives.parse_xml(document, "a.xml")
    from lxml import etree
    root = etree.fromstring(document, archives._parser())
    assert "root:" not in etree.tostring(root).decode()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = [d for d in project["dependencies"] if re.match(r"lxml\b", d)]
    assert pins and all(re.search(r">=\s*([5-9]|\d\d)", p) for p in pins), pins
