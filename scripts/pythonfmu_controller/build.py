"""Builds fmu/PyHandForceController.fmu from hand_force_controller.py.

Runs `pythonfmu build -f scripts/pythonfmu_controller/hand_force_controller.py
-d fmu/` (with the venv's pythonfmu) and then writes the units (pythonfmu 0.7
has no unit attribute) into the archive's modelDescription.xml: the
UnitDefinitions and a `unit` on every Real of PyHandForceController.UNITS,
and the outputs as ModelStructure/InitialUnknowns (FMI 2.0 requires them for
outputs whose initial is "calculated"; fmpy's validation checks it).

    /work/main/.venv/bin/python scripts/pythonfmu_controller/build.py [dest_dir]
"""

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SCRIPT = HERE / "hand_force_controller.py"

# SI base-unit exponents of the units used.
BASE_UNITS = {
    "m": {"m": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "N/m": {"kg": "1", "s": "-2"},
    "N/(m.s)": {"kg": "1", "s": "-3"},
    "N/s": {"kg": "1", "m": "1", "s": "-3"},
    "s": {"s": "1"},
}


def patch_model_description(fmu: Path, units: dict) -> None:
    with zipfile.ZipFile(fmu) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = ET.fromstring(entries["modelDescription.xml"])
    # UnitDefinitions comes right after the CoSimulation element (FMI 2.0 order).
    ud = ET.Element("UnitDefinitions")
    for name in sorted(set(units.values())):
        u = ET.SubElement(ud, "Unit", name=name)
        ET.SubElement(u, "BaseUnit", BASE_UNITS[name])
    children = list(root)
    idx = [i for i, c in enumerate(children) if c.tag == "CoSimulation"][0]
    root.insert(idx + 1, ud)
    for sv in root.iter("ScalarVariable"):
        name = sv.get("name")
        real = sv.find("Real")
        if real is not None and name in units:
            real.set("unit", units[name])
    # FMI 2.0: outputs with initial="calculated" (the default for outputs) are
    # InitialUnknowns; pythonfmu 0.7 lists them under Outputs only.
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        iu = ET.SubElement(structure, "InitialUnknowns")
        for u in outputs:
            ET.SubElement(iu, "Unknown", index=u.get("index"))
    ET.indent(root)
    entries["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)
    tmp.replace(fmu)


def build(dest: Path = ROOT / "fmu") -> Path:
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    pythonfmu = Path(sys.executable).with_name("pythonfmu")
    cmd = [str(pythonfmu), "build", "-f", str(SCRIPT), "-d", str(dest)]
    subprocess.run(cmd, check=True, cwd=HERE, capture_output=True, text=True)
    fmu = dest / "PyHandForceController.fmu"
    patch_model_description(fmu, units())
    return fmu


def units() -> dict:
    """PyHandForceController.UNITS, read from the source without importing
    it: an imported `hand_force_controller` would sit in sys.modules and be
    the module an in-process PythonFMU instance gets instead of the copy
    packed in its resources/."""
    tree = ast.parse(SCRIPT.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "UNITS" for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise RuntimeError(f"no UNITS in {SCRIPT}")


if __name__ == "__main__":
    print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "fmu"))
