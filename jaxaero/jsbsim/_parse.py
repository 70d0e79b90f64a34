"""Reading a JSBSim aircraft file: metrics, mass balance, tanks, aerodynamics, FCS.

Numbers stay in JSBSim's internal units here (ft, in for locations, lbs, slug ft², rad);
`_model` converts to SI. Everything this slice does not model is refused with the file,
the element and its line, never silently dropped.

A model section (``<metrics>``, ``<mass_balance>``, ``<ground_reactions>``,
``<propulsion>``, ``<aerodynamics>``, ``<external_reactions>``, ``<buoyant_forces>``) may
name a file, ``<metrics file="Metrics.xml"/>``: JSBSim (``FGModel::Upload``,
``FGModelLoader::Open``) reads it relative to the aircraft's folder
(``FGModel::FindFullPathName``; ``.xml`` appended unless the name ends so), requires its
root to be the same element, and reads the section with the file's children after the
element's own; here the element itself may hold only ``<property>``s (they override the
file's) and documentation beside ``file=`` (`_uploaded`).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ._fcs import Component, component_property, parse_component
from ._functions import Function, normalise, parse_function, parse_property
from ._xml import Node, convert, fail, number, read_xml, triplet, value_in

#: Aerodynamic axes by name: (group, index, frame).
_FORCE_AXES = {
    "DRAG": ("wind", 0),
    "SIDE": ("side", 1),
    "LIFT": ("wind", 2),
    "X": ("body", 0),
    "Y": ("body", 1),
    "Z": ("body", 2),
    "AXIAL": ("axial", 0),
    "NORMAL": ("axial", 2),
}
_MOMENT_AXES = {"ROLL": 0, "PITCH": 1, "YAW": 2}
# alphalimits only defines properties (aero/alpha-max-rad, ...) that a file may read; those
# are refused by name where read. hysteresis_limits sets aero/stall-hyst-norm (a state:
# `stall_hysteresis`).
_AERO_ELEMENTS = (
    "axis",
    "function",
    "property",
    "alphalimits",
    "hysteresis_limits",
    "aero_ref_pt_shift_x",
    "documentation",
)
_TOP_LEVEL = {
    "fileheader",
    "metrics",
    "mass_balance",
    "ground_reactions",
    "propulsion",
    "aerodynamics",
    "flight_control",
    "system",
    "autopilot",
    "output",
    "input",
    "external_reactions",
    "buoyant_forces",
}


@dataclasses.dataclass
class Parsed:
    """The pieces of one aircraft file (JSBSim units)."""

    file: str
    name: str
    metrics: dict  # name -> value (ft, ft², rad) and "AERORP", "EYEPOINT" (in)
    empty_weight: float  # lbs
    empty_cg: tuple  # in, structural frame
    empty_inertia: np.ndarray  # slug ft², about the empty c.g., body axes
    point_masses: list  # (weight lbs, location in, own inertia slug ft² 3x3)
    tanks: list  # (contents lbs, location in, own inertia slug ft² (3,))
    engines: list  # the <engine> nodes
    force_frame: str  # "wind", "body" or "axial"
    forces: tuple  # 3 tuples of Function (about the reference point)
    forces_at_cg: tuple  # 3 tuples of Function
    moments: tuple  # 3 tuples of Function
    functions: dict  # every named function of <aerodynamics>: name -> Function
    aero_declared: dict  # <property value=...> of <aerodynamics>: name -> value
    rp_shift: Function | None
    components: list  # FCS/system components, in order
    fcs_functions: dict  # functions of the FCS/systems: name -> Function
    declared: dict  # <property value=...> of FCS/systems: name -> value
    has_fcs: bool = False
    root: Path | None = None  # JSBSim's root folder (for engine files), if known
    excluded: dict = dataclasses.field(default_factory=dict)  # property -> default
    external: Node | None = None  # the <external_reactions> element, if it has children
    hysteresis: tuple | None = None  # <hysteresis_limits>: (min rad, max rad, where)


def aircraft_file(name_or_path, root) -> Path:
    """The XML file of ``name_or_path``: a path to a file, or an aircraft name looked up
    as ``<root>/aircraft/<name>/<name>.xml``."""
    p = Path(os.fspath(name_or_path))
    if p.suffix.lower() == ".xml" or p.is_file():
        return p
    if root is None:
        import jsbsim  # the pip package's data folder, only for root=None

        root = jsbsim.get_default_root_dir()
    return Path(root) / "aircraft" / str(name_or_path) / f"{name_or_path}.xml"


def _matrix(node: Node) -> np.ndarray:
    """JSBSim's inertia matrix from ixx … iyz (``ReadInertiaMatrix``), slug ft²."""
    i = {k: value_in(node, k, "SLUG*FT2", 0.0) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    if node.attrib.get("negated_crossproduct_inertia") == "false":
        sx, sz, sy = 1.0, -1.0, 1.0
    else:
        sx, sz, sy = -1.0, 1.0, -1.0
    return np.array(
        [
            [i["ixx"], sx * i["ixy"], sz * i["ixz"]],
            [sx * i["ixy"], i["iyy"], sy * i["iyz"]],
            [sz * i["ixz"], sy * i["iyz"], i["izz"]],
        ]
    )


def _shape_inertia(form: Node, weight_lbs: float) -> np.ndarray:
    """A point mass's own inertia from its ``<form shape=...>`` (``PointMass::
    CalculateShapeInertia``), slug ft²."""
    r = value_in(form, "radius", "FT", 0.0)
    length = value_in(form, "length", "FT", 0.0)
    m = weight_lbs / 32.174049
    shape = form.attrib.get("shape", "")
    if shape == "tube":
        i = (m * r * r, m / 12.0 * (6 * r * r + length**2))
    elif shape == "cylinder":
        i = (m / 2.0 * r * r, m / 12.0 * (3 * r * r + length**2))
    elif shape == "sphere":
        i = (2.0 * m * r * r / 3.0,) * 2
    elif shape == "ball":
        i = (2.0 * m * r * r / 5.0,) * 2
    else:
        return np.zeros((3, 3))  # JSBSim: an unknown shape adds no inertia of its own
    return np.diag([i[0], i[1], i[1]])


def _metrics(node: Node | None, file: str) -> dict:
    if node is None:
        raise ValueError(f"{file!r}: the aircraft has no <metrics>; JSBSim needs one.")
    out = {}
    for tag, key, unit in (
        ("wingarea", "Sw", "FT2"),
        ("wingspan", "bw", "FT"),
        ("chord", "cbarw", "FT"),
        ("htailarea", "Sh", "FT2"),
        ("htailarm", "lh", "FT"),
        ("vtailarea", "Sv", "FT2"),
        ("vtailarm", "lv", "FT"),
        ("wing_incidence", "iw", "RAD"),
    ):
        out[key] = value_in(node, tag, unit, 0.0)
    out["AERORP"] = (0.0, 0.0, 0.0)
    out["EYEPOINT"] = (0.0, 0.0, 0.0)  # FGAircraft's default: the structural origin
    for loc in node.findall("location"):
        if loc.attrib.get("name") in ("AERORP", "EYEPOINT"):
            out[loc.attrib["name"]] = triplet(loc, "IN")
    return out


def _mass_balance(node: Node | None, file: str):
    if node is None:
        raise ValueError(f"{file!r}: the aircraft has no <mass_balance>; JSBSim needs one.")
    empty = value_in(node, "emptywt", "LBS", 0.0)
    cg = (0.0, 0.0, 0.0)
    for loc in node.findall("location"):
        if loc.attrib.get("name") == "CG":
            cg = triplet(loc, "IN")
    masses = []
    for pm in node.findall("pointmass"):
        loc, weight = pm.find("location"), pm.find("weight")
        if loc is None or weight is None:
            raise fail(pm, "a <pointmass> needs <weight> and <location>.")
        w = convert(number(weight), weight, "LBS")
        form = pm.find("form")
        own = _matrix(pm) if form is None else _shape_inertia(form, w)
        masses.append((w, triplet(loc, "IN"), own))
    return empty, cg, _matrix(node), masses


def _tanks(node: Node | None) -> list:
    out = []
    if node is None:
        return out
    for tank in node.findall("tank"):
        if tank.find("grain_config") is not None:
            raise fail(tank.find("grain_config"), "solid-propellant tanks are not supported yet.")
        loc = tank.find("location")
        if loc is None:
            raise fail(tank, "a <tank> needs a <location>.")
        contents = value_in(tank, "contents", "LBS", 0.0)
        radius = value_in(tank, "radius", "IN", 0.0)
        factor = value_in(tank, "inertia_factor", "", 1.0)
        own = contents / 32.174049 * factor * 0.4 * radius**2 / 144.0 if radius > 0 else 0.0
        out.append((contents, triplet(loc, "IN"), np.full(3, own)))
    return out


def _aerodynamics(node: Node | None, file: str):
    if node is None:
        raise ValueError(f"{file!r}: the aircraft has no <aerodynamics>.")
    functions: dict[str, Function] = {}
    forces = [[], [], []]
    at_cg = [[], [], []]
    moments = [[], [], []]
    groups = set()
    rp_shift = None
    declared = {}
    hysteresis = None
    for child in node.children:
        if child.tag not in _AERO_ELEMENTS:
            raise fail(child, f"<{child.tag}> in <aerodynamics> is not supported yet.")
        if child.tag == "hysteresis_limits":
            hysteresis = _hysteresis_limits(child)
        elif child.tag == "function":
            f = parse_function(child)
            functions[f.name] = f
        elif child.tag == "property":
            declared[parse_property(child).name] = float(child.attrib.get("value", 0.0))
        elif child.tag == "aero_ref_pt_shift_x":
            inner = child.find("function")
            if inner is None:
                raise fail(child, "needs a <function>.")
            rp_shift = parse_function(inner, "aero/aero-rp-shift-x")
        elif child.tag == "axis":
            name = child.attrib.get("name", "")
            frame = child.attrib.get("frame", "")
            if name in _MOMENT_AXES:
                if frame not in ("", "BODY"):
                    raise fail(child, f"moments in frame={frame!r} are not supported yet.")
                target = moments[_MOMENT_AXES[name]]
            elif name in _FORCE_AXES:
                group, index = _FORCE_AXES[name]
                if name in ("X", "Y", "Z") and frame not in ("", "BODY"):
                    raise fail(child, f"forces in frame={frame!r} are not supported yet.")
                if group != "side":
                    groups.add(group)
                target = index
            else:
                raise fail(child, f"unknown axis name={name!r}.")
            for fnode in child.children:
                if fnode.tag == "documentation":
                    continue
                if fnode.tag != "function":
                    raise fail(fnode, f"<{fnode.tag}> in an <axis> is not supported.")
                f = parse_function(fnode)
                if f.name:
                    functions[f.name] = f
                if name in _MOMENT_AXES:
                    target.append(f)
                elif fnode.attrib.get("apply_at_cg") == "true":
                    at_cg[target].append(f)
                else:
                    forces[target].append(f)
    if len(groups) > 1:
        raise fail(node, f"mixes force axis systems {sorted(groups)}; JSBSim refuses that too.")
    frame = groups.pop() if groups else "wind"
    return (
        frame,
        tuple(map(tuple, forces)),
        tuple(map(tuple, at_cg)),
        tuple(map(tuple, moments)),
        functions,
        rp_shift,
        declared,
        hysteresis,
    )


def _hysteresis_limits(node: Node):
    """``(min, max, where)`` of ``<hysteresis_limits>`` in rad (``unit=`` of the element,
    default RAD, as ``FGAerodynamics::Load``)."""
    unit = node.attrib.get("unit", "RAD") or "RAD"
    out = []
    for tag in ("min", "max"):
        child = node.find(tag)
        if child is None:
            raise fail(node, f"<hysteresis_limits> needs <{tag}>.")
        out.append(convert(number(child), dataclasses.replace(child, attrib={"unit": unit}), "RAD"))
    return out[0], out[1], node.where


#: The sections JSBSim's models read through ``FGModel::Upload`` (a ``file=`` allowed).
_UPLOADED = (
    "metrics",
    "mass_balance",
    "ground_reactions",
    "propulsion",
    "aerodynamics",
    "external_reactions",
    "buoyant_forces",
)
#: The top-level elements that may name a file (the systems: `_section_children`).
_FILE_ALLOWED = (*_UPLOADED, "system", "autopilot", "flight_control")


def _model_file(node: Node, folder: Path) -> Path:
    """The file of a model section's ``file=``: relative to the aircraft's folder, with
    ``.xml`` appended unless it ends so (``FGModel::FindFullPathName``, ``CheckPathName``);
    an absolute one as it is, ``.xml`` appended if it has no extension
    (``FGXMLFileRead::LoadXMLDocument``)."""
    name = node.attrib["file"]
    path = Path(name)
    if not path.is_absolute():
        path = folder / path
        if path.suffix != ".xml":
            path = path.with_name(path.name + ".xml")
    elif not path.suffix:
        path = path.with_name(path.name + ".xml")
    if not path.is_file():
        raise fail(
            node,
            f"its file={name!r} is missing (looked for {str(path)!r}, relative to the "
            "aircraft's folder as JSBSim does).",
        )
    return path


def _uploaded(node: Node | None, folder: Path) -> Node | None:
    """A model section as JSBSim reads it (``FGModel::Upload``): without ``file=`` the
    element itself; with it, the element with the file's children (the file's root must be
    the same element), then its own ``<property>``s, and the file root's attributes where
    the element has none of that name (``Element::MergeAttributes``)."""
    if node is None or "file" not in node.attrib:
        return node
    path = _model_file(node, folder)
    try:
        document = read_xml(path, "JSBSim file")
    except ValueError as e:
        raise fail(node, f"its file={node.attrib['file']!r} cannot be read: {e}") from None
    if document.tag != node.tag:
        raise fail(
            node,
            f"its file {str(path)!r} holds a <{document.tag}>, not a <{node.tag}> (JSBSim "
            "refuses that too).",
        )
    return dataclasses.replace(
        node,
        attrib={**document.attrib, **node.attrib},
        children=[*document.children, *_local_properties(node)],
    )


def _local_properties(node: Node) -> list:
    """The ``<property>`` children of an element with ``file=`` (JSBSim's overrides of the
    file's, ``FGModel::Upload``), which follow the file's children; anything else there
    but documentation is refused."""
    local = []
    for child in node.children:
        if child.tag == "property":
            local.append(child)
        elif child.tag not in ("documentation", "description"):
            raise fail(child, f"<{child.tag}> in a <{node.tag} file=...> is not supported yet.")
    return local


def _system_file(node: Node, folder: Path, root: Path | None) -> Path:
    name = node.attrib["file"]
    name = name if name.endswith(".xml") else f"{name}.xml"
    candidates = [folder / "Systems" / name, folder / name]
    if root is not None:
        candidates.append(root / "systems" / name)
    for c in candidates:
        if c.is_file():
            return c
    raise fail(
        node,
        f"the system file {name!r} is missing (looked for "
        f"{', '.join(repr(str(c)) for c in candidates)}).",
    )


def _section_children(section: Node, folder: Path, root: Path | None) -> tuple:
    """``(element, children)`` of a ``<flight_control>``/``<system>``/``<autopilot>``:
    with ``file=``, the file's children and then the ``<property>``s of the element itself
    (JSBSim's overrides, ``FGModel::Upload``)."""
    if "file" not in section.attrib:
        return section, section.children
    document = read_xml(_system_file(section, folder, root), "JSBSim system file")
    return document, [*document.children, *_local_properties(section)]


def _fcs(sections: list[Node], folder: Path, root: Path | None):
    components: list[Component] = []
    functions: dict[str, Function] = {}
    declared: dict[str, float] = {}
    for section in sections:
        section, children = _section_children(section, folder, root)
        for child in children:
            if child.tag == "channel":
                for c in child.children:
                    if c.tag not in ("documentation", "description"):
                        components.append(parse_component(c))
            elif child.tag == "property":  # without value=: declared, 0 unless set already
                prop = parse_property(child)
                if "value" in child.attrib or prop.name not in declared:
                    declared[prop.name] = float(child.attrib.get("value", 0.0))
            elif child.tag == "function":
                f = parse_function(child)
                functions[f.name] = f
            elif child.tag not in ("documentation", "description"):
                raise fail(child, f"<{child.tag}> in <{section.tag}> is not supported yet.")
    return components, functions, declared


def system_names(section: Node) -> tuple:
    """The names ``load(..., exclude_systems=...)`` knows a section by: its ``name=`` and
    its ``file=``."""
    return tuple(section.attrib[k] for k in ("name", "file") if section.attrib.get(k))


def _excluded_properties(sections: list[Node], folder: Path, root: Path | None) -> dict:
    """What the excluded ``sections`` would define (component names and ``<output>``s,
    ``<function name=...>``, ``<property>``): property -> its default (a ``<property>``'s
    ``value=``, else 0). Their components are not parsed (a sensor in them is fine)."""
    out: dict[str, float] = {}
    for section in sections:
        _, children = _section_children(section, folder, root)
        for child in children:
            if child.tag == "property":
                name = parse_property(child).name
                out[name] = float(child.attrib.get("value", out.get(name, 0.0)))
            elif child.tag == "function" and child.attrib.get("name"):
                out.setdefault(normalise(child.attrib["name"]), 0.0)
            elif child.tag == "channel":
                for c in child.children:
                    if c.tag in ("documentation", "description"):
                        continue
                    if c.attrib.get("name"):
                        out.setdefault(component_property(c.attrib["name"]), 0.0)
                    for o in c.findall("output"):
                        out.setdefault(normalise(o.inner_text()), 0.0)
    return out


def _split_sections(top: Node, exclude: tuple) -> tuple:
    """The kept and the excluded FCS/system sections (``exclude``: names or files)."""
    sections = [c for c in top.children if c.tag in ("flight_control", "system", "autopilot")]
    if isinstance(exclude, str):
        raise ValueError(
            f"load: exclude_systems must be a tuple of system names; got the string {exclude!r} "
            f"(write ({exclude!r},))."
        )
    exclude = tuple(exclude)
    known = [n for s in sections for n in system_names(s)]
    unknown = [n for n in exclude if n not in known]
    if unknown:
        raise ValueError(
            f"{top.file!r}: exclude_systems names {', '.join(map(repr, unknown))}, not a system "
            f"of this aircraft; its systems are {', '.join(map(repr, known)) or 'none'}."
        )
    dropped = [s for s in sections if set(system_names(s)) & set(exclude)]
    return [s for s in sections if s not in dropped], dropped


def parse(
    path: Path, root, *, aerodynamics_only: bool = False, exclude_systems: tuple = ()
) -> Parsed:
    """Read the aircraft file at ``path`` (its systems from ``root``'s ``systems`` folder
    or the aircraft's ``Systems`` folder); with ``aerodynamics_only``, the metrics, mass
    balance, tanks and aerodynamics alone (no FCS, systems or other forces are read);
    ``exclude_systems``: the sections left out (by ``name=`` or ``file=``), what they define
    in ``Parsed.excluded``."""
    top = read_xml(path, "JSBSim aircraft file")
    file = os.fspath(path)
    folder = Path(path).parent
    if top.tag != "fdm_config":
        raise fail(top, "is not a JSBSim aircraft file (its root element is not <fdm_config>).")
    for child in [] if aerodynamics_only else top.children:
        if child.tag not in _TOP_LEVEL:
            raise fail(child, f"<{child.tag}> is not supported yet.")
        if "file" in child.attrib and child.tag not in _FILE_ALLOWED:
            raise fail(child, f"file= on <{child.tag}> is not supported yet.")
    # The first of each (JSBSim's FindElement), read as FGModel::Upload does.
    tags = (
        ("metrics", "mass_balance", "propulsion", "aerodynamics")
        if aerodynamics_only
        else _UPLOADED
    )
    sections = {tag: _uploaded(top.find(tag), folder) for tag in tags}
    buoyant = sections.get("buoyant_forces")
    if buoyant is not None and buoyant.children:
        raise fail(
            buoyant,
            f"<{buoyant.tag}> is not supported yet (in flight: no forces but "
            "aerodynamics and gravity).",
        )
    empty, cg, inertia, masses = _mass_balance(sections["mass_balance"], file)
    propulsion = sections["propulsion"]
    frame, forces, at_cg, moments, functions, shift, aero_declared, hysteresis = _aerodynamics(
        sections["aerodynamics"], file
    )
    systems, dropped = _split_sections(top, exclude_systems)
    if aerodynamics_only:
        systems, dropped = [], []
    root_path = None if root is None else Path(root)
    if root_path is None:
        candidate = Path(path).resolve().parent.parent.parent
        root_path = candidate if (candidate / "systems").is_dir() else None
    components, fcs_functions, declared = _fcs(systems, folder, root_path)
    excluded = _excluded_properties(dropped, folder, root_path)
    external = None if aerodynamics_only else sections["external_reactions"]
    return Parsed(
        file=file,
        name=top.attrib.get("name", Path(path).stem),
        metrics=_metrics(sections["metrics"], file),
        empty_weight=empty,
        empty_cg=cg,
        empty_inertia=inertia,
        point_masses=masses,
        tanks=_tanks(propulsion),
        engines=[] if propulsion is None else propulsion.findall("engine"),
        force_frame=frame,
        forces=forces,
        forces_at_cg=at_cg,
        moments=moments,
        functions=functions,
        aero_declared=aero_declared,
        rp_shift=shift,
        components=components,
        fcs_functions=fcs_functions,
        declared=declared,
        has_fcs=bool(systems),
        root=root_path,
        excluded=excluded,
        external=external if external is not None and external.children else None,
        hysteresis=hysteresis,
    )
