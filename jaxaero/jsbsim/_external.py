"""JSBSim's ``<external_reactions>``: forces and moments of given magnitude and direction.

As ``FGExternalReactions`` and ``FGExternalForce`` define them: each ``<force name=N
frame=F>`` is ``magnitude · d`` with ``d`` its ``<direction>`` normalised to 1 (in frame
``F``) and the magnitude the property ``external_reactions/N/magnitude`` (lbf), acting at
its ``<location>`` (structural frame, in); each ``<moment name=N frame=F>`` is
``magnitude · d`` with the magnitude ``external_reactions/N/magnitude-lbsft`` (lbf ft).
The frame takes them to body axes: ``BODY`` (JSBSim's default, also where ``frame`` is
absent) as they are, ``LOCAL`` from the local NED frame (``Tl2b``), ``WIND`` from the wind
axes of α and β (``Tw2b``); a force's moment about the c.g. is ``r × F`` with ``r`` its
location relative to the c.g. in body axes (``FGForce::GetBodyForces``). The magnitudes
are inputs of the model (default 0, JSBSim's initial value). Not modelled (refused with
the element and its line): ``frame="INERTIAL"``, a magnitude given by a ``<function>``,
the model's own ``<property>`` and ``<function>`` elements.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array
from .._frames import matvec3
from ._aerodynamics import structural_to_body
from ._xml import Node, fail, triplet

#: The frames of a force or moment (``FGExternalForce::bind``): name -> code.
FRAMES = {"BODY": 0, "LOCAL": 1, "WIND": 2}


class ExternalReactions(eqx.Module):
    """The external forces and moments of one aircraft (JSBSim units: lbf, ft).

    ``names``: each force's or moment's magnitude property; ``frames``: its frame code
    (`FRAMES`); ``moment``: whether it is a moment; ``directions`` (n, 3): unit vectors;
    ``arms_b_ft`` (n, 3): the force's location relative to the c.g., body axes (0 for a
    moment).
    """

    names: tuple = eqx.field(static=True)
    frames: tuple = eqx.field(static=True)
    moment: tuple = eqx.field(static=True)
    directions: Array
    arms_b_ft: Array

    def inputs(self) -> dict:
        """The magnitude properties and their defaults (0)."""
        return dict.fromkeys(self.names, 0.0)

    def force_moment(self, env, dcm_b_o, dcm_b_a) -> tuple:
        """The total body-axis force (lbf) and moment about the c.g. (lbf ft) at the
        magnitudes of ``env`` (``dcm_b_o``: body from local NED, ``dcm_b_a``: body from
        wind axes)."""
        transforms = (jnp.eye(3), dcm_b_o, dcm_b_a)
        force = jnp.zeros(3)
        moment = jnp.zeros(3)
        for i, name in enumerate(self.names):
            vector_b = matvec3(transforms[self.frames[i]], env.get(name) * self.directions[i])
            if self.moment[i]:
                moment = moment + vector_b
            else:
                force = force + vector_b
                moment = moment + jnp.cross(self.arms_b_ft[i], vector_b)
        return force, moment


def parse_external_reactions(node: Node, cg_in) -> ExternalReactions:
    """The ``<external_reactions>`` element ``node`` (``cg_in``: the c.g., structural, in)."""
    names, frames, moments, directions, arms = [], [], [], [], []
    for child in node.children:
        if child.tag in ("documentation", "description"):
            continue
        if child.tag not in ("force", "moment"):
            raise fail(child, f"<{child.tag}> in <external_reactions> is not supported yet.")
        name = child.attrib.get("name", "").strip()
        if not name:
            raise fail(child, f"a <{child.tag}> needs a name=.")
        frame = child.attrib.get("frame", "BODY").strip() or "BODY"
        if frame not in FRAMES:
            raise fail(
                child,
                f"frame={frame!r} is not supported yet (jaxaero.jsbsim reads {', '.join(FRAMES)}).",
            )
        for inner in child.children:
            if inner.tag not in ("location", "direction", "documentation", "description"):
                raise fail(
                    inner, f"<{inner.tag}> in an external <{child.tag}> is not supported yet."
                )
        direction = child.find("direction")
        if direction is None:
            raise fail(child, f"an external <{child.tag}> needs a <direction>.")
        d = np.asarray(triplet(direction, "IN"))
        norm = np.linalg.norm(d)
        if norm == 0:
            raise fail(direction, "the direction is the zero vector (a force of none).")
        is_moment = child.tag == "moment"
        if is_moment:
            arm = np.zeros(3)
        else:
            location = child.find("location")
            if location is None:
                raise fail(child, "an external <force> needs a <location>.")
            arm = structural_to_body(triplet(location, "IN"), cg_in)
        suffix = "magnitude-lbsft" if is_moment else "magnitude"
        names.append(f"external_reactions/{name}/{suffix}")
        frames.append(FRAMES[frame])
        moments.append(is_moment)
        directions.append(d / norm)
        arms.append(arm)
    if len(set(names)) != len(names):
        raise fail(node, "two forces or moments share a name.")
    return ExternalReactions(
        tuple(names),
        tuple(frames),
        tuple(moments),
        jnp.asarray(np.reshape(directions, (-1, 3))),
        jnp.asarray(np.reshape(arms, (-1, 3))),
    )
