"""The model-description fix-up: what PythonFMU 0.7.0's ``modelDescription.xml`` lacks for FMI 2.0.

PythonFMU writes ``<ModelStructure>`` with only ``<Outputs>``. FMI 2.0 (section 2.2.8) requires
``<InitialUnknowns>`` to list every output and calculated parameter whose ``initial`` is ``approx`` or
``calculated`` (an output's default), so ``fmpy.validation.validate_fmu`` reports "ModelStructure/
InitialUnknowns does not contain the expected set of variables" for any FMU with an output (reproduced on a
one-output toy; ``tests/test_fmu.py`` keeps checking that it is still so, to tell when the workaround can
go). The fix belongs upstream, in ``Fmi2Slave.to_xml``. PythonFMU's ``Real`` has no ``unit`` either.

:func:`fix_model_description` completes the element :meth:`pythonfmu.Fmi2Slave.to_xml` returns (the slave's
``to_xml`` calls it, so the builder writes the fixed file; choice: fix the tree before it is written rather
than rewrite the zip after, because then there is one writer). It adds

* ``unit`` to each ``Real`` named in ``units`` and the ``<UnitDefinitions>`` they use (SI base units);
* ``<Outputs>`` with ``dependencies=""``: no output depends directly on an input (they are states of the
  integration at the communication point; an input acts only through a ``doStep``), which lets a host
  such as Simulink break no algebraic loop;
* ``<InitialUnknowns>``: the outputs and calculated parameters, depending on the parameters (FMI's
  default when ``dependencies`` is absent: on all knowns).
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

__all__ = ["BASE_UNITS", "fix_model_description", "missing_initial_unknowns"]

BASE_UNITS = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
}
"""Each unit an ``ahv`` FMU uses, as exponents of FMI's base units."""

_BEFORE_UNITS = ("ModelExchange", "CoSimulation")
"""The children of ``fmiModelDescription`` that precede ``UnitDefinitions`` (FMI 2.0 schema order)."""


def _variables(root: Element) -> list[Element]:
    return list(root.find("ModelVariables"))


def missing_initial_unknowns(root: Element) -> list[str]:
    """The names of the outputs and calculated parameters that FMI 2.0 requires in ``InitialUnknowns``
    and ``root`` does not list there (what ``validate_fmu`` reports on PythonFMU's own description).

    Examples
    --------
    >>> from xml.etree.ElementTree import fromstring
    >>> md = fromstring('<fmiModelDescription><ModelVariables><ScalarVariable name="y" causality="output">'
    ...                 '<Real/></ScalarVariable></ModelVariables><ModelStructure/></fmiModelDescription>')
    >>> missing_initial_unknowns(md)
    ['y']
    >>> missing_initial_unknowns(fix_model_description(md, {}))
    []
    """
    listed = set()
    node = root.find("ModelStructure/InitialUnknowns")
    if node is not None:
        listed = {int(u.get("index")) for u in node.findall("Unknown")}
    need = []
    for i, v in enumerate(_variables(root), start=1):
        causality, initial = v.get("causality", "local"), v.get("initial")
        if causality in ("output", "calculatedParameter") and initial in (None, "approx", "calculated"):
            if i not in listed:
                need.append(v.get("name"))
    return need


def fix_model_description(root: Element, units: dict[str, str]) -> Element:
    """Complete PythonFMU's model description in place (module docstring) and return it.

    Parameters
    ----------
    root : Element
        ``fmiModelDescription``, as :meth:`pythonfmu.Fmi2Slave.to_xml` returns it.
    units : dict of str to str
        The unit of each Real variable by name (:data:`ahv.fmu.config.UNITS`); each must be a key of
        :data:`BASE_UNITS`.
    """
    used: list[str] = []
    outputs, initial = [], []
    for i, v in enumerate(_variables(root), start=1):
        name, causality = v.get("name"), v.get("causality", "local")
        real = v.find("Real")
        if real is not None and name in units:
            unit = units[name]
            if unit not in BASE_UNITS:
                raise ValueError(f"fix_model_description: unit {unit!r} of {name!r} is not in BASE_UNITS")
            real.set("unit", unit)
            if unit not in used:
                used.append(unit)
        if causality == "output":
            outputs.append(i)
        if causality in ("output", "calculatedParameter") and v.get("initial") in (
            None,
            "approx",
            "calculated",
        ):
            initial.append(i)
    if used and root.find("UnitDefinitions") is None:
        children = list(root)
        at = max((k + 1 for k, c in enumerate(children) if c.tag in _BEFORE_UNITS), default=0)
        defs = Element("UnitDefinitions")
        for unit in used:
            SubElement(
                SubElement(defs, "Unit", name=unit),
                "BaseUnit",
                {k: str(e) for k, e in BASE_UNITS[unit].items()},
            )
        root.insert(at, defs)
    structure = root.find("ModelStructure")
    if structure is None:
        structure = SubElement(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    if outputs:
        node = SubElement(structure, "Outputs")
        for i in outputs:
            SubElement(node, "Unknown", index=str(i), dependencies="")
    if initial:
        node = SubElement(structure, "InitialUnknowns")
        for i in initial:
            SubElement(node, "Unknown", index=str(i))
    return root
