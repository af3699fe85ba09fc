"""Writes fmu/LaryngoscopyWithHand.ssp: the tongue and the hand-force
controller as an SSP 1.0 archive for Ecos (and any SSP importer).

Archive contents:

* SystemStructure.ssd: components `tongue` (resources/Laryngoscopy.fmu) and
  `hand` (resources/<controller>.fmu), connections tongue.view -> hand.view
  and hand.blade_force -> tongue.blade_force, DefaultExperiment (0 to
  --stop-time, with the OSP FixedStepAlgorithm annotation that libcosim
  reads; Ecos takes its step from the caller).
* ssv/tongue_easy.ssv, ssv/tongue_difficult.ssv: the parameter sets `easy`
  (prosthesis_thickness 0) and `difficult` (0.015 m), both with
  use_builtin_load_curve = false, bound to the tongue through
  ssd:ParameterBinding source="ssv/...". Ecos groups the bindings of every
  component by the ssv:ParameterSet name and applies the set named in
  init(parameter_set=...) (ecos src/ecos/ssp/ssp.cpp, ssp_loader.cpp); with
  no set named the tongue keeps use_builtin_load_curve = true and ignores
  the hand, so always name one.

Ecos's SSP reader (pugixml) matches the element names with their prefixes,
so the prefixes must be exactly ssd:, ssc: and ssv:.

    /work/main/.venv/bin/python scripts/build_ssp.py [--controller fmu/X.fmu] [--out ...]

Default controller: fmu/HandForceController.fmu if it exists, otherwise
fmu/PyHandForceController.fmu (built by scripts/pythonfmu_controller/build.py
if missing).
"""

import argparse
import sys
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "fmu"
TONGUE_FMU = FMU_DIR / "Laryngoscopy.fmu"
RUST_CONTROLLER = FMU_DIR / "HandForceController.fmu"
PY_CONTROLLER = FMU_DIR / "PyHandForceController.fmu"
DEFAULT_SSP = FMU_DIR / "LaryngoscopyWithHand.ssp"

NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"'
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from couple import CASES as THICKNESS, TONGUE_START  # noqa: E402  the one operating point


def _ssp_type(value) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    return "String"


# The two cases: the tongue's parameters (name -> (SSP type, value)): the
# operating point of scripts/couple.py (its docstring gives the sources) with
# the case's prosthesis_thickness.
CASES = {
    case: {
        name: (_ssp_type(value), value)
        for name, value in dict(TONGUE_START, prosthesis_thickness=thickness).items()
    }
    for case, thickness in THICKNESS.items()
}

# Connections (start element, start connector, end element, end connector).
CONNECTIONS = [
    ("tongue", "view", "hand", "view"),
    ("hand", "blade_force", "tongue", "blade_force"),
]


def default_controller() -> Path:
    if RUST_CONTROLLER.exists():
        return RUST_CONTROLLER
    if not PY_CONTROLLER.exists():
        build_pythonfmu_controller(FMU_DIR)
    return PY_CONTROLLER


def build_pythonfmu_controller(dest: Path) -> Path:
    """scripts/pythonfmu_controller/build.py's build(dest), imported by path
    (its module name `build` would clash with the PyPI package)."""
    import importlib.util

    path = ROOT / "scripts" / "pythonfmu_controller" / "build.py"
    spec = importlib.util.spec_from_file_location("pythonfmu_controller_build", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build(Path(dest))


def _value(kind: str, value) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    return repr(float(value)) if kind == "Real" else str(value)


def ssv(name: str, params: dict) -> str:
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssv:ParameterSet {NS} version="1.0" name={quoteattr(name)}>',
        "  <ssv:Parameters>",
    ]
    for pname, (kind, value) in params.items():
        lines.append(f"    <ssv:Parameter name={quoteattr(pname)}>")
        lines.append(f'      <ssv:{kind} value="{_value(kind, value)}"/>')
        lines.append("    </ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(lines)


def ssd(controller_name: str, stop_time: float, step: float) -> str:
    tongue_params = "".join(
        f'          <ssd:Connector name="{p}" kind="parameter"><ssc:{k}/></ssd:Connector>\n'
        for p, (k, _) in CASES["easy"].items()
    )
    bindings = "".join(
        f'          <ssd:ParameterBinding source="ssv/tongue_{case}.ssv"/>\n' for case in CASES
    )
    conns = "".join(
        f'      <ssd:Connection startElement="{a}" startConnector="{b}" '
        f'endElement="{c}" endConnector="{d}"/>\n'
        for a, b, c, d in CONNECTIONS
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} name="LaryngoscopyWithHand" version="1.0">
  <ssd:System name="LaryngoscopyWithHand" description="Tongue (finite elements) pressed by the anaesthetist's hand: hand.blade_force drives the blade, tongue.view feeds the hand's PI force controller">
    <ssd:Elements>
      <ssd:Component name="tongue" source="resources/Laryngoscopy.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="blade_force" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="view" kind="output"><ssc:Real/></ssd:Connector>
{tongue_params}        </ssd:Connectors>
        <ssd:ParameterBindings>
{bindings}        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="hand" source="resources/{controller_name}" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="view" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="blade_force" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="force_demand" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="view_error" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="at_force_limit" kind="output"><ssc:Boolean/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
{conns}    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm>
          <osp:FixedStepAlgorithm baseStepSize="{step!r}"/>
        </osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def build_ssp(
    out: Path = DEFAULT_SSP,
    controller: Path | None = None,
    tongue: Path = TONGUE_FMU,
    stop_time: float = 10.0,
    step: float = 0.01,
) -> Path:
    controller = Path(controller) if controller else default_controller()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd(controller.name, stop_time, step))
        for case, params in CASES.items():
            z.writestr(f"ssv/tongue_{case}.ssv", ssv(case, params))
        z.write(tongue, "resources/Laryngoscopy.fmu")
        z.write(controller, f"resources/{controller.name}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controller", type=Path, default=None)
    ap.add_argument("--tongue", type=Path, default=TONGUE_FMU)
    ap.add_argument("--out", type=Path, default=DEFAULT_SSP)
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--step", type=float, default=0.01)
    a = ap.parse_args()
    print(build_ssp(a.out, a.controller, a.tongue, a.stop_time, a.step))


if __name__ == "__main__":
    main()
