"""Tiny FMUs for the master's tests, built from these sources with pythonfmu.

==========================  =====================================================================
TinySource.fmu              y = offset + slope*t, n (Integer), flag (Boolean), label (String); can fail
TinyGain.fmu                y = sign*k*u if enable else 0 (feedthrough from u, sign, enable); tag_out = tag
TinyIntegrator.fmu          x(t+h) = x(t) + h*u(t); x has no direct feedthrough (dependencies="")
TinyIntegratorDefaultXml    the same with pythonfmu's XML: x without a dependencies attribute
==========================  =====================================================================
"""

from __future__ import annotations

from pathlib import Path

from pythonfmu import FmuBuilder

HERE = Path(__file__).parent
SOURCES = {
    "source": ("tiny_source.py", ()),
    "gain": ("tiny_gain.py", ()),
    "integrator": ("tiny_integrator.py", ()),
    "integrator_default_xml": ("tiny_integrator_default_xml.py", ("tiny_integrator.py",)),
}


def build_tiny_fmus(dest: Path) -> dict[str, Path]:
    """Build every tiny FMU into ``dest``; returns ``{"source": path, "gain": path, ...}``."""
    fmus = {}
    for key, (script, extra) in SOURCES.items():
        project_files = [HERE / "_structure.py", *(HERE / f for f in extra)]
        fmus[key] = Path(FmuBuilder.build_FMU(HERE / script, dest=dest, project_files=project_files))
    return fmus
