"""modelDescription.xml (FMI 2.0 and 3.0) and buildDescription.xml of the line's FMU.

Examples
--------
>>> v = [FmuVariable("time", "independent", "continuous", "K_TIME", 0, "time"),
...      FmuVariable("span1.tension_N", "output", "continuous", "K_AUX", 0, "tension")]
>>> xml = model_description(v, version=3, model_name="m", identifier="m", token="{x}",
...                         step=0.001, description="d")
>>> '<Output valueReference="1" dependencies="" />' in xml
True
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from webtension.export.fmu.variables import UNITS, FmuVariable

__all__ = ["build_description", "model_description", "stubs"]

_SOURCES = ("model.c", "fmi{v}.c")


def _number(value: float) -> str:
    if value != value:
        return "NaN"
    if value in (float("inf"), float("-inf")):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


def _units(variables: list[FmuVariable]) -> ET.Element:
    root = ET.Element("UnitDefinitions")
    used = {v.unit for v in variables if v.unit}
    for _, (unit, base) in UNITS.items():
        if unit in used:
            u = ET.SubElement(root, "Unit", name=unit)
            ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in base.items()})
    return root


def _feedthrough(v: FmuVariable) -> bool:
    """Outputs that depend on this instant's inputs (the controller sample, drive torques)."""
    return v.kind in ("K_MEAS", "K_CMD", "K_FLAGS") or (
        v.kind == "K_AUX" and v.name.endswith((".torque_Nm", ".actuator_force_N")))


def model_description(variables: list[FmuVariable], *, version: int, model_name: str,
                      identifier: str, token: str, step: float, description: str) -> str:
    """The modelDescription.xml text of a co-simulation FMU.

    Parameters
    ----------
    variables : list of FmuVariable
        Value reference = position.
    version : int
        2 or 3.
    model_name, identifier : str
        Model name and model identifier (the shared library's name).
    token : str
        GUID (FMI 2) / instantiation token (FMI 3).
    step : float
        The model's fixed step, s (DefaultExperiment stepSize, fixedInternalStepSize).
    description : str
        One paragraph.

    Returns
    -------
    str
    """
    attrs = {"fmiVersion": "3.0" if version == 3 else "2.0", "modelName": model_name,
             "description": description, "generationTool": "webtension export fmu",
             "variableNamingConvention": "flat"}
    attrs["instantiationToken" if version == 3 else "guid"] = token
    root = ET.Element("fmiModelDescription", attrs)
    cs = ET.SubElement(root, "CoSimulation", modelIdentifier=identifier,
                       canHandleVariableCommunicationStepSize="true")
    if version == 3:
        cs.set("fixedInternalStepSize", repr(step))
    else:
        files = ET.SubElement(cs, "SourceFiles")
        for name in _SOURCES:
            ET.SubElement(files, "File", name=name.format(v=2))
    root.append(_units(variables))
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="30.0",
                  stepSize=repr(step))
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        a = {"name": v.name, "valueReference": str(vr), "causality": v.causality,
             "variability": v.variability, "description": v.description}
        if v.causality == "independent":
            del a["variability"]
            a["variability"] = "continuous"
        if version == 3:
            if v.start is not None:
                a["start"] = _number(v.start)
            if v.unit:
                a["unit"] = v.unit
            ET.SubElement(mv, "Float64", a)
        else:
            sv = ET.SubElement(mv, "ScalarVariable", a)
            real = {}
            if v.start is not None:
                real["start"] = _number(v.start)
            if v.unit:
                real["unit"] = v.unit
            ET.SubElement(sv, "Real", real)
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [(vr, v) for vr, v in enumerate(variables) if v.causality == "output"]
    inputs = [vr for vr, v in enumerate(variables) if v.causality == "input"]
    if version == 3:
        for vr, v in outputs:
            deps = " ".join(str(i) for i in inputs) if _feedthrough(v) else ""
            ET.SubElement(ms, "Output", valueReference=str(vr), dependencies=deps)
        for vr, v in outputs:
            deps = " ".join(str(i) for i in inputs) if _feedthrough(v) else ""
            ET.SubElement(ms, "InitialUnknown", valueReference=str(vr), dependencies=deps)
    else:
        out_el = ET.SubElement(ms, "Outputs")
        init_el = ET.SubElement(ms, "InitialUnknowns")
        for parent in (out_el, init_el):
            for vr, v in outputs:
                deps = " ".join(str(i + 1) for i in inputs) if _feedthrough(v) else ""
                ET.SubElement(parent, "Unknown", index=str(vr + 1), dependencies=deps)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def build_description(identifier: str) -> str:
    """``sources/buildDescription.xml`` of an FMI 3 FMU (how to compile the sources).

    Parameters
    ----------
    identifier : str
        The model identifier.

    Returns
    -------
    str
    """
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    fs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for name in _SOURCES:
        ET.SubElement(fs, "SourceFile", name=name.format(v=3))
    ET.SubElement(bc, "Library", name="m")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*\b(fmi[23]\w+)TYPE\s*\(([^;]*?)\)\s*;", re.S)


def stubs(function_types_header: str, implemented: str) -> str:
    """C definitions, refusing with an error status, of every FMI function not implemented.

    Parameters
    ----------
    function_types_header : str
        Text of ``fmi2FunctionTypes.h`` or ``fmi3FunctionTypes.h`` (the ``...TYPE`` typedefs).
    implemented : str
        The wrapper's C text: a function defined there (``name(`` at a line start after its
        return type) gets no stub.

    Returns
    -------
    str
    """
    out = []
    for ret, name, params in _TYPEDEF.findall(function_types_header):
        if re.search(rf"^[\w\s\*]*\b{name}\(", implemented, re.M):
            continue
        ret = " ".join(ret.split())
        prefix = name[:4]
        if ret.endswith("Status"):
            value = f" return {prefix}Error;"
        elif ret == "void":
            value = ""
        else:
            value = " return NULL;"
        decls, names = [], []
        for k, p in enumerate(q.strip() for q in params.split(",")):
            if not p or p == "void":
                decls.append(p)
                continue
            words = p.replace("*", " * ").replace("[", " [").split()
            if len([w for w in words if w not in ("const", "*", "[]")]) == 1:
                p = p.replace("[", f" wt_p{k}[", 1) if "[" in p else f"{p} wt_p{k}"
            names.append(p.replace("*", " ").split("[")[0].split()[-1])
            decls.append(" ".join(p.split()))
        unused = "".join(f" (void){n};" for n in names)
        out.append(f"{ret} {name}({', '.join(decls)}) {{{unused}{value} }}")
    return "\n".join(out) + "\n"
