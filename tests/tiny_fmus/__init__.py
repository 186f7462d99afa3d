"""Tiny FMUs for the master's tests, built from these sources with pythonfmu.

==========================  =====================================================================
TinySource.fmu              y = offset + slope*t, n (Integer), flag (Boolean), label (String); can fail
TinyGain.fmu                y = sign*k*u if enable else 0 (feedthrough from u, sign, enable); tag_out = tag
TinyIntegrator.fmu          x(t+h) = x(t) + h*u(t); x has no direct feedthrough (dependencies="")
TinyIntegratorDefaultXml    the same with pythonfmu's XML: x without a dependencies attribute
TinyGainTyped.fmu           typed.typed_gain: TinyGain whose XML declares sign an Enumeration, k min/max
TinyFlaky.fmu               y = u; setting u above set_limit, or reading y with u above get_limit, fails
TinyLinear.fmu              in C, c_fmu.build_c_fmu: x' = ax + bu, y = cx + du (exact); stop_at
==========================  =====================================================================
"""

from __future__ import annotations

from pathlib import Path

from pythonfmu import FmuBuilder

from orchestration.master import System

HERE = Path(__file__).parent
SOURCES = {
    "source": ("tiny_source.py", ()),
    "gain": ("tiny_gain.py", ()),
    "integrator": ("tiny_integrator.py", ()),
    "integrator_default_xml": ("tiny_integrator_default_xml.py", ("tiny_integrator.py",)),
    "flaky": ("tiny_flaky.py", ()),
}


def build_tiny_fmus(dest: Path) -> dict[str, Path]:
    """Build every tiny FMU into ``dest``; returns ``{"source": path, "gain": path, ...}``."""
    fmus = {}
    for key, (script, extra) in SOURCES.items():
        project_files = [HERE / "_structure.py", *(HERE / f for f in extra)]
        fmus[key] = Path(FmuBuilder.build_FMU(HERE / script, dest=dest, project_files=project_files))
    return fmus


def chain(fmus: dict[str, Path], integrator: str = "integrator") -> System:
    """src -> g1 (k=2) -> g2 (k=3) -> int, src.y = 1 + t: two feedthrough links and a state."""
    system = System("chain")
    system.add_instance("src", fmus["source"])
    system.add_instance("g1", fmus["gain"])
    system.add_instance("g2", fmus["gain"])
    system.add_instance("int", fmus[integrator])
    system.set_start("src.offset", 1.0)
    system.set_start("g1.k", 2.0)
    system.set_start("g2.k", 3.0)
    system.connect("src.y", "g1.u")
    system.connect("g1.y", "g2.u")
    system.connect("g2.y", "int.u")
    return system
