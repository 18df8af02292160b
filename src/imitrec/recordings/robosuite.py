"""Poses from recorded MuJoCo states: robosuite recordings, by forward kinematics.

A robosuite recording (``demo.hdf5`` of ``collect_human_demonstrations.py``, and
the robomimic, MimicGen and LIBERO files made from it) keeps, per demonstration,
the MuJoCo model it was recorded with (the XML text in the ``model_file``
attribute, or a file of the ``models/`` folder beside it) and the state at every
step, ``states`` ``(T, 1 + nq + nv)``: ``[time, qpos, qvel]`` (MuJoCo's flattened
state as robosuite writes it; a trailing ``act`` is accepted).  The pose of a
body or site at a step is MuJoCo's forward kinematics (``mj_kinematics``) of that
step's ``qpos``: only the ``mujoco`` package is needed, no robosuite.

**Meshes are not needed.**  Such XML names its meshes and textures by absolute
paths on the machine that recorded it, which rarely exist elsewhere, and MuJoCo
refuses to compile a model whose files are missing.  So the model is read with
:class:`mujoco.MjSpec` and stripped of every file-backed asset before it is
compiled: mesh, height-field and SDF geoms become small spheres, meshes,
height fields, skins and textures are deleted, materials lose their textures.
Kinematics does not depend on geoms: body and site frames are the same, only the
bodies' inertia (never used here) changes.  Compiling without meshes is also
fast (no convex hulls), which matters with one model per demonstration.

Errors raise :class:`~imitrec.errors.InputError` naming the file and the place.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..poses import quat_from_matrix
from .mjcf_checks import check_model_xml


def _reason(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _mujoco(source: str):
    # MuJoCo reads MUJOCO_GL once, at its first import: choose the offscreen backend
    # first, or pictures drawn later in the same process (imitrec paper) cannot render
    from ..physics._backend import configure_gl

    configure_gl()
    try:
        import mujoco
    except ImportError:  # pragma: no cover - the sim extra is missing
        raise InputError(
            source,
            "",
            "poses from MuJoCo states need the mujoco package (pip install 'imitrec[sim]')",
        ) from None
    return mujoco


def model_without_assets(xml: str, source: str, where: str):
    """Compile MuJoCo XML text without its meshes, textures, height fields and skins.

    Parameters
    ----------
    xml : str
        An MJCF model (``<mujoco>...``), e.g. a robosuite ``model_file``.
    source, where : str
        The file and the place the XML came from, for messages.

    Returns
    -------
    mujoco.MjModel
        Body, site and joint frames as in the full model.
    """
    mujoco = _mujoco(source)
    check_model_xml(xml, source, where)  # no other file read, a bounded size
    try:
        spec = mujoco.MjSpec.from_string(xml)
    except Exception as error:  # noqa: BLE001 - mujoco raises plain ValueErrors
        raise InputError(source, where, f"cannot read the model XML ({_reason(error)})") from None
    replaced = (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF)
    for geom in spec.geoms:
        if geom.type in replaced:
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [0.005, 0.0, 0.0]
            geom.meshname = ""
            geom.hfieldname = ""
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    for element in [*spec.skins, *spec.meshes, *spec.hfields, *spec.textures]:
        spec.delete(element)
    spec.compiler.LRopt.mode = mujoco.mjtLRMode.mjLRMODE_NONE  # no simulation to compile
    try:
        return spec.compile()
    except Exception as error:  # noqa: BLE001
        raise InputError(
            source, where, f"cannot compile the model XML ({_reason(error)})"
        ) from None


def _names(model, kind, count: int) -> list[str]:
    mujoco = _mujoco("")
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(count)]


def _unknown(kind: str, name: str, names: list[str]) -> str:
    named = [n for n in names if n]
    close = difflib.get_close_matches(name, named, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    shown = ", ".join(named[:12]) + (", ..." if len(named) > 12 else "")
    plural = {"body": "bodies", "site": "sites", "joint": "joints"}.get(kind, "bodies and sites")
    return f"no {kind} {name!r} in the model{hint} ({len(named)} {plural}: {shown or 'none'})"


class StateKinematics:
    """Forward kinematics of one compiled model over recorded states.

    Parameters
    ----------
    model : mujoco.MjModel
    source, where : str
        The file and the place of the model, for messages.
    """

    def __init__(self, model, source: str, where: str):
        self.mujoco = _mujoco(source)
        self.model = model
        self.data = self.mujoco.MjData(model)
        self.source = source
        self.where = where

    # ----------------------------------------------------------------- names

    def _id(self, kind: str, name: str, where: str) -> int:
        mujoco = self.mujoco
        objects = {
            "body": (mujoco.mjtObj.mjOBJ_BODY, self.model.nbody),
            "site": (mujoco.mjtObj.mjOBJ_SITE, self.model.nsite),
            "joint": (mujoco.mjtObj.mjOBJ_JOINT, self.model.njnt),
        }
        obj, count = objects[kind]
        index = mujoco.mj_name2id(self.model, obj, name)
        if index < 0:
            raise InputError(
                self.source, where, _unknown(kind, name, _names(self.model, obj, count))
            )
        return index

    def frame_kind(self, name: str, where: str) -> str:
        """``"site"`` or ``"body"``: what ``name`` is in the model (a site first)."""
        mujoco = self.mujoco
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0:
            return "site"
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
            return "body"
        names = _names(self.model, mujoco.mjtObj.mjOBJ_BODY, self.model.nbody)
        names += _names(self.model, mujoco.mjtObj.mjOBJ_SITE, self.model.nsite)
        raise InputError(self.source, where, _unknown("body or site", name, names))

    # ----------------------------------------------------------------- states

    def qpos(self, states: np.ndarray, where: str) -> np.ndarray:
        """The ``qpos`` ``(T, nq)`` of robosuite states ``(T, 1 + nq + nv [+ na])``."""
        m = self.model
        width = states.shape[1] if states.ndim == 2 else 0
        expected = (1 + m.nq + m.nv, 1 + m.nq + m.nv + m.na)
        if states.ndim != 2 or width not in expected:
            raise InputError(
                self.source,
                where,
                f"has {width} columns per step; the model (nq={m.nq}, nv={m.nv}) needs "
                f"[time, qpos, qvel] = {expected[0]} columns: is it this demonstration's model?",
            )
        return states[:, 1 : 1 + m.nq]

    def poses(
        self, qpos: np.ndarray, frames: Sequence[tuple[str, str]], where: str
    ) -> dict[tuple[str, str], np.ndarray]:
        """Poses ``(T, 7)`` ``[x, y, z, qx, qy, qz, qw]`` in MuJoCo's world frame.

        Parameters
        ----------
        qpos : ndarray, shape (T, nq)
        frames : sequence of (kind, name)
            ``("body", name)`` or ``("site", name)``.
        where : str
            The place for messages about an unknown name.

        Notes
        -----
        One ``mj_kinematics`` per step (MuJoCo's Python API has no batched
        kinematics); each step copies ``qpos`` in and the requested frames out.
        """
        mujoco, m, d = self.mujoco, self.model, self.data
        bodies = sorted({self._id("body", n, where) for k, n in frames if k == "body"})
        sites = sorted({self._id("site", n, where) for k, n in frames if k == "site"})
        steps = len(qpos)
        # whole arrays copied per step (no indexing inside the loop), columns picked after
        xpos = np.empty((steps, m.nbody, 3)) if bodies else None
        xquat = np.empty((steps, m.nbody, 4)) if bodies else None
        spos = np.empty((steps, m.nsite, 3)) if sites else None
        smat = np.empty((steps, m.nsite, 9)) if sites else None
        d_qpos, d_xpos, d_xquat, d_spos, d_smat = d.qpos, d.xpos, d.xquat, d.site_xpos, d.site_xmat
        kinematics = mujoco.mj_kinematics
        for t in range(steps):
            d_qpos[:] = qpos[t]
            kinematics(m, d)
            if bodies:
                xpos[t] = d_xpos
                xquat[t] = d_xquat
            if sites:
                spos[t] = d_spos
                smat[t] = d_smat
        out: dict[tuple[str, str], np.ndarray] = {}
        for index in bodies:
            quat = np.roll(xquat[:, index], -1, axis=1)  # MuJoCo is wxyz
            quat /= np.linalg.norm(quat, axis=1, keepdims=True)
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, index)
            out[("body", name)] = np.concatenate([xpos[:, index], quat], axis=1)
        if sites:
            quats = quat_from_matrix(smat[:, sites].reshape(steps, len(sites), 3, 3))
            for column, index in enumerate(sites):
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, index)
                out[("site", name)] = np.concatenate([spos[:, index], quats[:, column]], axis=1)
        return out

    def joint_positions(self, qpos: np.ndarray, joints: Sequence[str], where: str) -> np.ndarray:
        """Positions ``(T, J)`` of slide or hinge joints (metres or radians)."""
        mujoco, m = self.mujoco, self.model
        columns = []
        for name in joints:
            index = self._id("joint", name, where)
            kind = m.jnt_type[index]
            if kind not in (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE):
                kind_name = mujoco.mjtJoint(kind).name.removeprefix("mjJNT_").lower()
                raise InputError(
                    self.source,
                    where,
                    f"joint {name!r} is a {kind_name} joint: an opening takes slide or "
                    "hinge joints",
                )
            columns.append(int(m.jnt_qposadr[index]))
        return qpos[:, columns]

    def describe(self) -> list[str]:
        """Lines naming the model's bodies, sites and one-degree-of-freedom joints."""
        mujoco, m = self.mujoco, self.model
        bodies = _names(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody)
        sites = _names(m, mujoco.mjtObj.mjOBJ_SITE, m.nsite)
        joints = [
            name
            for name, kind in zip(
                _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt), m.jnt_type, strict=True
            )
            if kind in (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE)
        ]
        return [
            f"bodies ({m.nbody}): " + ", ".join(n or "(unnamed)" for n in bodies),
            f"sites ({m.nsite}): " + (", ".join(n or "(unnamed)" for n in sites) or "none"),
            f"slide and hinge joints ({len(joints)}): " + (", ".join(joints) or "none"),
            f"states: [time, qpos ({m.nq}), qvel ({m.nv})] = {1 + m.nq + m.nv} columns",
        ]
