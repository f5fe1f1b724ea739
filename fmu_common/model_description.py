"""The FMI 2.0 modelDescription.xml of a slave, written from its declared variables.

pythonfmu 0.7's ``to_xml`` omits InitialUnknowns (``fmpy validate`` then rejects any calculated
output), units and dependencies.  The guid is derived from the sources: two builds of the same
sources give the same file (docs/fmus.md, "Model descriptions").
"""
import uuid
from xml.etree.ElementTree import Element, SubElement

from fmu_common.units import REAL_TYPES, UNITS

#: the Tool of the variables' annotations: the valid range with open or closed ends, the recommended one
ANNOTATION_TOOL = "ansftsmc-fmu"
GUID_NAMESPACE = uuid.UUID("6d1c3a52-5d7e-4f2b-9a63-2f1f0c3b7e11")


def xml_number(x):
    """A Real as written to XML: the shortest repr that reads back to the same float."""
    return repr(float(x))


def model_guid(model_name, source_digest):
    """The guid of ``model_name`` built from sources with digest ``source_digest``."""
    return "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{model_name}:{source_digest}")) + "}"


def _description(slave):
    """The model's one-line text, then what the FMU needs on the target (its form, set by the build)."""
    form = slave.runtime or "Lean: needs a CPython 3 with a shared libpython on the target."
    text = slave.model_description_text.rstrip(". ")
    return f"{text}. {form}" if text else form


def build_model_description(slave):
    """Return the ``fmiModelDescription`` element of ``slave`` (an ``FmuSlave``)."""
    name = slave.modelName
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": name,
        "guid": model_guid(name, slave.source_digest),
        "description": _description(slave),
        "generationTool": f"ansftsmc-fmu {slave.project_version} (pythonfmu)",
        "version": slave.project_version,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    SubElement(root, "CoSimulation", {
        "modelIdentifier": name,
        "needsExecutionTool": "false" if slave.runtime else "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    real_types = sorted({v.declared_type for v in slave.variables if v.base_type == "Real"})
    _unit_definitions(root, real_types)
    _type_definitions(root, real_types, slave.variables)
    categories = SubElement(root, "LogCategories")
    for category, description in slave.log_categories.items():
        SubElement(categories, "Category", {"name": category, "description": description})
    SubElement(root, "DefaultExperiment", dict(slave.default_experiment_values))
    model_variables = SubElement(root, "ModelVariables")
    for variable in slave.variables:
        _scalar_variable(model_variables, variable)
    _model_structure(root, slave)
    return root


def _unit_definitions(root, real_types):
    """The units of the Real types, with their SI base units and display units."""
    unit_definitions = SubElement(root, "UnitDefinitions")
    for unit in sorted({REAL_TYPES[t][1] for t in real_types}):
        exponents, display_units = UNITS[unit]
        unit_element = SubElement(unit_definitions, "Unit", {"name": unit})
        SubElement(unit_element, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        for display, factor in display_units:
            SubElement(unit_element, "DisplayUnit", {"name": display, "factor": repr(factor)})


def _type_definitions(root, real_types, variables):
    """A SimpleType per Real type (quantity, unit) and per enumeration."""
    type_definitions = SubElement(root, "TypeDefinitions")
    for type_name in real_types:
        quantity, unit, display_unit = REAL_TYPES[type_name]
        simple = SubElement(type_definitions, "SimpleType", {"name": type_name})
        attributes = {"quantity": quantity, "unit": unit}
        if display_unit:
            attributes["displayUnit"] = display_unit
        SubElement(simple, "Real", attributes)
    enumerations = {v.declared_type: v.enumeration for v in variables if v.enumeration is not None}
    for type_name, items in sorted(enumerations.items()):
        simple = SubElement(type_definitions, "SimpleType", {"name": type_name})
        enumeration = SubElement(simple, "Enumeration")
        for index, (item, description) in enumerate(items, start=1):
            SubElement(enumeration, "Item", {"name": item, "value": str(index),
                                             "description": description})


def _scalar_variable(model_variables, variable):
    """One ScalarVariable: its attributes, then its type element with unit, bounds and start."""
    attributes = {"name": variable.name, "valueReference": str(variable.value_reference),
                  "description": variable.description, "causality": variable.causality,
                  "variability": variable.variability}
    if variable.causality == "output":
        attributes["initial"] = "calculated"
    elif variable.causality == "parameter":
        attributes["initial"] = "exact"
    scalar = SubElement(model_variables, "ScalarVariable", attributes)
    if variable.base_type == "Real":
        quantity, unit, display_unit = REAL_TYPES[variable.declared_type]
        type_attributes = {"declaredType": variable.declared_type, "unit": unit}
        if display_unit:
            type_attributes["displayUnit"] = display_unit
        if variable.valid is not None:
            # FMI min/max are closed bounds; an open end is checked strictly by the FMU.
            if variable.valid.low is not None:
                type_attributes["min"] = xml_number(variable.valid.low)
            if variable.valid.high is not None:
                type_attributes["max"] = xml_number(variable.valid.high)
        if variable.causality != "output":
            type_attributes["start"] = xml_number(variable.start)
        SubElement(scalar, "Real", type_attributes)
    elif variable.base_type == "Integer" and variable.enumeration is not None:
        SubElement(scalar, "Enumeration", {"declaredType": variable.declared_type,
                                           "start": str(variable.start)})
    elif variable.base_type == "Integer":
        type_attributes = {}
        if variable.valid is not None:
            if variable.valid.low is not None:
                type_attributes["min"] = str(int(variable.valid.low))
            if variable.valid.high is not None:
                type_attributes["max"] = str(int(variable.valid.high))
        type_attributes["start"] = str(variable.start)
        SubElement(scalar, "Integer", type_attributes)
    else:
        SubElement(scalar, "Boolean", {"start": "true" if variable.start else "false"})
    ranges = {kind: str(interval) for kind, interval in (("valid", variable.valid),
                                                         ("recommended", variable.recommended)) if interval is not None}
    if ranges and variable.enumeration is None:
        # FMI min/max cannot say an open end or a recommended range: a vendor annotation does
        SubElement(SubElement(SubElement(scalar, "Annotations"), "Tool", {"name": ANNOTATION_TOOL}), "Range", ranges)


def _model_structure(root, slave):
    """Outputs (no direct feedthrough) and InitialUnknowns with the dependencies the model declares."""
    structure = SubElement(root, "ModelStructure")
    outputs = [index for index, v in enumerate(slave.variables, start=1) if v.causality == "output"]
    if not outputs:
        return
    # Outputs of these co-simulation slaves change only in fmi2DoStep: no direct feedthrough.
    outputs_element = SubElement(structure, "Outputs")
    for index in outputs:
        SubElement(outputs_element, "Unknown", {"index": str(index), "dependencies": ""})
    # Each output's initial value depends on the knowns its model declares ("": none; no attribute:
    # all), so that a host ordering initialisation by them (OMSimulator) sees no false algebraic loop.
    initial = SubElement(structure, "InitialUnknowns")
    position = {id(v): i for i, v in enumerate(slave.variables, start=1)}
    for index in outputs:
        attributes = {"index": str(index)}
        knowns = slave.initial_dependency_variables(slave.variables[index - 1])
        if knowns is not None:
            attributes["dependencies"] = " ".join(str(position[id(v)]) for v in knowns)
        SubElement(initial, "Unknown", attributes)
