"""Export a scenario as an SSP 1.0 archive (System Structure and Parameterization).

``SystemStructure.ssd``, ``resources/<component>.fmu`` and a ``.ssv`` per component with
parameters, in the subset of SSP 1.0 that the importers of OMSimulator, libcosim, Ecos and
fmpy all read (prefixes, bindings, Integer twins of enumerations, step-size annotations,
no libcosim worker threads by default).  See docs/engines.md.
"""
import shutil
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, register_namespace, tostring

from cosim.system import model_description, portable_values

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
PREFIXES = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "oms": OMS, "osp": OSP}
ANNOTATION_TYPE = "org.cosim.cosimulation"   # this library's own: step size, master, step order
OMS_ANNOTATION_TYPE = "org.openmodelica"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
#: the name OMSimulator's Python importer gives the master of co-simulation FMUs that name
#: none; a solver of this name in the system's annotation is the one they get
OMS_DEFAULT_SOLVER = "oms_ma_default"

for _prefix, _uri in PREFIXES.items():
    register_namespace(_prefix, _uri)


def xml_number(x):
    """A Real as written to XML: the shortest repr that reads back to the same float (as FMI's)."""
    return repr(float(x))


def _tag(prefix, name):
    return f"{{{PREFIXES[prefix]}}}{name}"


def _xml(root):
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root)


def _units(descriptions):
    units = {}
    for md in descriptions.values():
        for unit in md.unitDefinitions:
            units[unit.name] = unit
    return units


def _type_element(parent, variable):
    attributes = {"unit": variable.unit} if variable.type == "Real" and variable.unit else {}
    SubElement(parent, _tag("ssc", variable.type), attributes)


def parameter_values_xml(values, md, name="parameters"):
    """A component's ``.ssv`` for {variable: value} as bytes (names relative to the component)."""
    root = Element(_tag("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    container = SubElement(root, _tag("ssv", "Parameters"))
    variables = {v.name: v for v in md.modelVariables}
    for variable, kind, value in portable_values(values, variables):
        text = xml_number(value) if kind == "Real" else ("true" if value else "false") if kind == "Boolean" \
            else str(value)
        parameter = SubElement(container, _tag("ssv", "Parameter"), {"name": variable})
        SubElement(parameter, _tag("ssv", kind), {"value": text})
    return _xml(root)


def _annotation(parent, kind):
    annotations = parent.find(_tag("ssd", "Annotations"))
    if annotations is None:
        annotations = SubElement(parent, _tag("ssd", "Annotations"))
    return SubElement(annotations, _tag("ssc", "Annotation"), {"type": kind})


def initialization_order(system, descriptions):
    """The components so that each comes after those whose outputs its connected outputs need at
    initialisation (the model descriptions' InitialUnknowns; none declared: all inputs); else in step order.

    Engines that initialise in the archive's order and cut a loop of connections before its first
    component (FMU containers) then cut it where no initial value depends on the cut.
    """
    ends = [(source.split(".", 1), target.split(".", 1)) for source, target in system.connections]
    sources = {(c, v) for (c, v), _ in ends}                    # the connected outputs
    needs = {name: set() for name in system.components}         # component -> those it needs at start
    for (sc, _), (tc, tv) in ends:
        for unknown in descriptions[tc].initialUnknowns:
            if (tc, unknown.variable.name) in sources and sc != tc and (
                    unknown.dependencies is None or tv in {d.name for d in unknown.dependencies}):
                needs[tc].add(sc)
    order, remaining = [], system.step_order()
    while remaining:
        ready = [name for name in remaining if not needs[name] & set(remaining)]
        name = (ready or remaining)[0]
        order.append(name)
        remaining.remove(name)
    return order


def system_structure_xml(scenario, descriptions, sources, bindings, worker_threads=0):
    """``SystemStructure.ssd`` of ``scenario`` as bytes; ``bindings`` = {component: .ssv path};
    ``worker_threads`` for libcosim (None: libcosim's default)."""
    system = scenario.system
    step = xml_number(scenario.step_size)
    root = Element(_tag("ssd", "SystemStructureDescription"), {"version": "1.0", "name": scenario.name})
    attributes = {"name": scenario.name}
    if scenario.description:
        attributes["description"] = scenario.description
    ssd_system = SubElement(root, _tag("ssd", "System"), attributes)
    elements = SubElement(ssd_system, _tag("ssd", "Elements"))
    connected = {}
    for source, target in system.connections:
        for endpoint in (source, target):
            component, variable = endpoint.split(".", 1)
            connected.setdefault(component, []).append(variable)
    for name in initialization_order(system, descriptions):
        md = descriptions[name]
        component = SubElement(elements, _tag("ssd", "Component"), {
            "name": name, "type": "application/x-fmu-sharedlibrary", "source": sources[name]})
        connectors = SubElement(component, _tag("ssd", "Connectors"))
        for variable in md.modelVariables:
            # Unconnected inputs are left out: they keep their start values, and fmpy.ssp
            # (0.3.x) wires an unconnected input connector to the previous connection's source.
            if variable.causality == "input" and variable.name not in connected.get(name, ()):
                continue
            # Enumerations are reached through their Integer twin: libcosim aborts on an
            # Enumeration connector.
            if variable.causality in ("input", "output", "parameter") and variable.type in ("Real", "Integer",
                                                                                             "Boolean"):
                connector = SubElement(connectors, _tag("ssd", "Connector"),
                                       {"name": variable.name, "kind": variable.causality})
                _type_element(connector, variable)
        if name in bindings:
            SubElement(SubElement(component, _tag("ssd", "ParameterBindings")), _tag("ssd", "ParameterBinding"),
                       {"source": bindings[name]})
    connections = SubElement(ssd_system, _tag("ssd", "Connections"))
    for source, target in system.connections:
        sc, sv = source.split(".", 1)
        tc, tv = target.split(".", 1)
        SubElement(connections, _tag("ssd", "Connection"), {"startElement": sc, "startConnector": sv,
                                                            "endElement": tc, "endConnector": tv})
    # OMSimulator reads the first annotation of the system only: its own goes first.
    oms = SubElement(_annotation(ssd_system, OMS_ANNOTATION_TYPE), _tag("oms", "Annotations"))
    information = SubElement(oms, _tag("oms", "SimulationInformation"),
                             {"name": OMS_DEFAULT_SOLVER, "method": "oms_ma", "fixedStepSize": step})
    SubElement(information, _tag("oms", "FixedStepMaster"),
               {"description": "oms-ma", "stepSize": step, "relativeTolerance": "0.0001"})
    SubElement(_annotation(ssd_system, ANNOTATION_TYPE), "CoSimulation",
               {"stepSize": step, "master": scenario.master, "order": " ".join(system.step_order())})
    units = _units(descriptions)
    if units:
        ssd_units = SubElement(root, _tag("ssd", "Units"))
        for unit in units.values():
            unit_element = SubElement(ssd_units, _tag("ssc", "Unit"), {"name": unit.name})
            base = {k: str(getattr(unit.baseUnit, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                    if unit.baseUnit is not None and getattr(unit.baseUnit, k)}
            if unit.baseUnit is not None and unit.baseUnit.factor != 1.0:
                base["factor"] = xml_number(unit.baseUnit.factor)
            SubElement(unit_element, _tag("ssc", "BaseUnit"), base)
    experiment = SubElement(root, _tag("ssd", "DefaultExperiment"), {
        "startTime": xml_number(scenario.start_time), "stopTime": xml_number(scenario.stop_time)})
    algorithm = SubElement(_annotation(experiment, OSP_ANNOTATION_TYPE), _tag("osp", "Algorithm"))
    fixed_step = {"baseStepSize": step}
    if worker_threads is not None:
        fixed_step["numWorkerThreads"] = str(int(worker_threads))
    SubElement(algorithm, _tag("osp", "FixedStepAlgorithm"), fixed_step)
    return _xml(root)


def export_ssp(scenario, path, worker_threads=0):
    """Write ``scenario`` (a :class:`cosim.scenario.Scenario`) as the SSP 1.0 archive ``path``; return it.

    ``worker_threads`` for libcosim: 0 the calling thread, None libcosim's default (docs/engines.md)."""
    path = Path(path)
    system = scenario.system
    descriptions = {name: model_description(fmu) for name, fmu in system.components.items()}
    sources = {name: f"resources/{name}.fmu" for name in system.components}
    parameters = {c: v for c, v in (system.parameters or {}).items() if v}
    bindings = {name: f"resources/{name}.ssv" for name in parameters}
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".part")
    with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", system_structure_xml(scenario, descriptions, sources, bindings,
                                                                     worker_threads))
        for name, fmu in system.components.items():
            archive.write(fmu, sources[name])
        for name, values in parameters.items():
            archive.writestr(bindings[name], parameter_values_xml(values, descriptions[name], scenario.name))
    shutil.move(temporary, path)
    return path
