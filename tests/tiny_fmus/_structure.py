"""Write a correct FMI 2.0 ModelStructure for the tiny test slaves.

pythonfmu lists every output without a ``dependencies`` attribute, which FMI 2.0 reads as
"depends on all inputs". The tiny slaves call :func:`model_structure` from ``to_xml`` to
state their real direct feedthrough.
"""

from xml.etree.ElementTree import Element, SubElement


def model_structure(root: Element, dependencies: dict[str, list[str]]) -> Element:
    """Rewrite ``root``'s ModelStructure from ``{output: [inputs it depends on]}``.

    Outputs missing from ``dependencies`` keep no ``dependencies`` attribute (all inputs).
    """
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [v.get("name") for v in variables if v.get("causality") == "output"]
    if outputs:
        node = SubElement(structure, "Outputs")
        for name in outputs:
            attrib = {"index": index[name]}
            if name in dependencies:
                attrib["dependencies"] = " ".join(index[d] for d in dependencies[name])
            SubElement(node, "Unknown", attrib)
        # FMI 2.0: outputs are InitialUnknowns (initial="calculated" by default)
        node = SubElement(structure, "InitialUnknowns")
        for name in outputs:
            attrib = {"index": index[name]}
            if name in dependencies:
                attrib["dependencies"] = " ".join(index[d] for d in dependencies[name])
            SubElement(node, "Unknown", attrib)
    return root
