"""TinyGain with declared types: what pythonfmu 0.7 cannot write (it has no Enumeration type).

:func:`typed_gain` copies a built TinyGain.fmu and edits only its modelDescription.xml:

- ``TypeDefinitions``: ``Sign``, an Enumeration (``negative`` = -1, ``off`` = 0,
  ``positive`` = 1), and ``Gain``, a Real with ``min="-10" max="10"``;
- ``sign`` becomes an Enumeration of type ``Sign`` (start ``positive``);
- ``k`` takes the type ``Gain`` and its own ``max="5"``, which overrides the type's.

Nothing else changes. The slave is the same: FMI 2.0 passes Enumerations through
``fmi2SetInteger``, which reaches the same Integer variable of the Python slave, so the FMU
computes ``y = sign * k * u`` with the item's value, as before.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

SIGN_ITEMS = {"negative": -1, "off": 0, "positive": 1}


def typed_gain(gain_fmu: Path, dest: Path) -> Path:
    """Write ``dest/TinyGainTyped.fmu``, TinyGain with the types above; returns its path."""
    with zipfile.ZipFile(gain_fmu) as source:
        entries = {info.filename: source.read(info) for info in source.infolist()}
    root = ET.fromstring(entries["modelDescription.xml"])
    # FMI 2.0 schema order: ... CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
    types = ET.Element("TypeDefinitions")
    sign = ET.SubElement(ET.SubElement(types, "SimpleType", {"name": "Sign"}), "Enumeration")
    for name, value in SIGN_ITEMS.items():
        ET.SubElement(sign, "Item", {"name": name, "value": str(value)})
    ET.SubElement(ET.SubElement(types, "SimpleType", {"name": "Gain"}), "Real", {"min": "-10", "max": "10"})
    root.insert(list(root).index(root.find("LogCategories")), types)
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    integer = variables["sign"].find("Integer")
    integer.tag = "Enumeration"
    integer.attrib = {"declaredType": "Sign", "start": "1"}
    variables["k"].find("Real").attrib.update({"declaredType": "Gain", "max": "5"})
    entries["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    path = Path(dest) / "TinyGainTyped.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries.items():
            target.writestr(name, data)
    return path
