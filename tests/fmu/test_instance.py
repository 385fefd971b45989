"""fmu/instance.py: the product's one instance class. The package hosts FMUs through it alone;
an instance loaded and never instantiated (a system the master refuses before it runs) closes
cleanly; what it reads from the model description agrees with the XML read independently."""
import ast
from pathlib import Path

from lxml import etree

import dynplat_fmu
from dynplat_fmu.fmu import host
from dynplat_fmu.fmu.instance import Instance, declared_unit

PACKAGE = Path(dynplat_fmu.__file__).parent
# The FMU host itself and its one instance class: nowhere else in the package is an FMU loaded or instantiated.
HOSTING = {PACKAGE / "fmu" / "host.py", PACKAGE / "fmu" / "instance.py"}


def hosting_calls(path: Path) -> list[str]:
    """The calls in `path` that load or instantiate an FMU other than through Instance, as "line: name"."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call):
            function = node.func
            name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None)
            owner = function.value if isinstance(function, ast.Attribute) else None
            hosting = name in ("FMU2Slave", "fmi2Instantiate", "open_instance") or (
                name in ("load", "instantiate") and isinstance(owner, ast.Name) and owner.id == "host")
            if hosting:
                found.append(f"{node.lineno}: {name}")
    return found


def test_the_package_hosts_fmus_only_through_instance():
    offenders = {str(p.relative_to(PACKAGE)): calls for p in sorted(PACKAGE.rglob("*.py")) if p not in HOSTING
                 and (calls := hosting_calls(p))}
    assert offenders == {}


def test_the_scan_sees_a_second_host(tmp_path):
    source = tmp_path / "other.py"
    source.write_text("from fmpy.fmi2 import FMU2Slave\nfrom .fmu import host\n"
                      "s = FMU2Slave(guid='g', unzipDirectory='.', modelIdentifier='m')\nhost.instantiate(s)\n"
                      "inst.instantiate(log)\n")
    assert hosting_calls(source) == ["3: FMU2Slave", "4: instantiate"]


def test_a_loaded_instance_never_instantiated_closes_cleanly(unpacked):
    directory, md = unpacked["ControlSum"]
    inst = Instance(directory, md, "refused")
    assert inst.fmu.component is None and inst.fmu.dll is not None
    inst.close()
    inst.close()   # twice is harmless
    assert inst.fmu.dll is None


def test_what_it_reads_of_the_model_description_is_the_xml(unpacked):
    """Outputs by type, each output's same-instant dependencies, declared units: against the
    modelDescription.xml read with lxml."""
    directory, md = unpacked["Platform"]
    xml = etree.parse(str(Path(directory) / "modelDescription.xml"))
    variables = xml.findall("ModelVariables/ScalarVariable")
    units = {t.get("name"): t.find("Real").get("unit") for t in xml.findall("TypeDefinitions/SimpleType")
             if t.find("Real") is not None}
    inst = Instance(directory, md, "probe")
    try:
        real_outputs = [int(v.get("valueReference")) for v in variables
                        if v.get("causality") == "output" and v.find("Real") is not None]
        assert inst.real_out == real_outputs
        inputs = {v.get("name") for v in variables if v.get("causality") == "input"}
        expected = set()
        for unknown in xml.findall("ModelStructure/Outputs/Unknown"):
            listed = unknown.get("dependencies")
            expected |= inputs if listed is None else {variables[int(i) - 1].get("name") for i in listed.split()}
        assert inst.feedthrough == expected
        for v in variables:
            real = v.find("Real")
            declared = real.get("unit") or units.get(real.get("declaredType")) if real is not None else None
            assert declared_unit(inst.variables[v.get("name")]) == declared, v.get("name")
    finally:
        inst.close()


def test_instantiate_takes_its_callbacks_from_the_logger(unpacked):
    """A LogRecorder gives the instance a componentEnvironment of its own; what it logs is its own."""
    directory, md = unpacked["ControlSum"]
    recorder = host.LogRecorder()
    first, second = (Instance.opened(directory, md, name, recorder, logging_on=True) for name in ("a", "b"))
    try:
        assert first.env != second.env
        u = next(v for v in md.modelVariables if v.causality == "input")
        assert first.status("setReal", [u.valueReference], [float("nan")]) > host.WARNING
        assert first.logged(host.ERROR) and not second.logged(host.ERROR)
    finally:
        first.close()
        second.close()
