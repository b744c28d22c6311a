"""The planar biped of §3 / Fig. 1: parameters, MJCF, and `apply` (parameters into an MJX model).

Frame: x forward, z up, the body moves in the x–z plane (root: slide x, slide z, hinge pitch about
+y). Bodies: world, torso (waist sphere + torso capsule), thigh/shank/foot for the left then the
right leg. Legs never touch each other; only the feet touch the floor.

Joint sign conventions (all angles 0 when standing straight):
  pitch  + = torso leaning forward          hip   + = thigh swung forward (flexion)
  knee   + = knee flexed (range starts at 0) ankle + = toes up (dorsiflexion)

`apply(model, params)` writes every body-dependent field of the model *and* the constants that
MuJoCo's compiler derives from them (subtree mass, invweights, dof_M0, acc0, bounding radii and
boxes, meaninertia); `tests/test_body.py` checks it against `mujoco.MjModel.from_xml_string`.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx
from mujoco.mjx._src import smooth as mjx_smooth
from mujoco.mjx._src import support as mjx_support

# --- Fixed (not evolved) geometry, SI units -------------------------------------------------
FOOT_RADIUS_M = 0.02  # capsule radius of the foot (the only geom touching the floor)
ANKLE_HEIGHT_M = 0.05  # ankle joint above the foot capsule's axis
HEEL_FRACTION = 1.0 / 3.0  # ankle sits this fraction of the foot length in front of the heel
THIGH_RADIUS_M = 0.05
SHANK_RADIUS_M = 0.04
TORSO_RADIUS_M = 0.07
HIP_HALF_WIDTH_M = 0.1  # lateral offset of each leg; visual only (no dof moves along y)
TORSO_MASS_RATIO = 1.5  # torso mass = 1.5 × waist mass (§3)

# --- Physics settings (justified by tests/test_body.py::test_timestep_accuracy) ---------------
TIMESTEP_S = 0.005
SOLVER_ITERATIONS = 4
LS_ITERATIONS = 6
JOINT_ARMATURE_KGM2 = 0.01  # reflected rotor inertia of each actuated joint
JOINT_DAMPING_NMS = 0.05  # small passive joint friction (N·m·s/rad)

# Evolvable ranges: one gene in [0, 1] per row, mapped linearly to [lo, hi].
# Mass ordering M_f < M_s < M_t holds by construction: M_s and M_f are fractions (< 1) of their
# parent segment. Offsets are fractions of the segment length L. Human proportions (Winter,
# "Biomechanics and motor control of human movement": thigh 10 %, shank 4.65 %, foot 1.45 % of
# body mass; segment COM at 0.43 L from the proximal joint) sit inside every range.
#   gene  field            range            unit     nominal
GENE_TABLE = (
    ("waist_mass_kg", 8.0, 16.0, "kg", 12.8),  # M_w; torso = 1.5 M_w; 32 kg together nominal
    ("thigh_mass_kg", 1.5, 4.5, "kg", 2.8),  # M_t
    ("shank_over_thigh", 0.3, 0.9, "-", 1.6 / 2.8),  # M_s = M_t × this
    ("foot_over_shank", 0.2, 0.9, "-", 0.6 / 1.6),  # M_f = M_s × this
    ("leg_length_m", 0.18, 0.30, "m", 0.23),  # L, each of thigh and shank
    ("thigh_com_along", 0.25, 0.60, "L", 0.43),  # Y_t / L, below the hip
    ("shank_com_along", 0.25, 0.60, "L", 0.43),  # Y_s / L, below the knee
    ("thigh_com_across", -0.15, 0.15, "L", 0.0),  # X_t / L, + = forward
    ("shank_com_across", -0.15, 0.15, "L", 0.0),  # X_s / L, + = forward
    ("foot_length_m", 0.10, 0.26, "m", 0.16),  # L_f
)
NUM_GENES = len(GENE_TABLE)

BODY_NAMES = ("world", "torso", "thigh_l", "shank_l", "foot_l", "thigh_r", "shank_r", "foot_r")
TORSO, FOOT_L, FOOT_R = 1, 4, 7
GEOM_NAMES = ("floor", "waist", "torso", "thigh_l", "shank_l", "foot_l", "thigh_r", "shank_r",
              "foot_r")  # fmt: skip
FOOT_GEOMS = (5, 8)
NQ = 9  # root x, root z, pitch, then (hip, knee, ankle) left, (hip, knee, ankle) right
LEG_JOINTS = ("hip", "knee", "ankle")  # each leg's actuated joints, in actuator order (L, then R)
HIP_RANGE_RAD = (-1.0, 1.6)
KNEE_RANGE_RAD = (0.0, 2.5)
ANKLE_RANGE_RAD = (-0.8, 0.8)


@struct.dataclass
class BodyParams:
    """One body in SI units. Derived: W = L/3, T = 2L + W/2, torso mass = 1.5 M_w."""

    waist_mass_kg: jax.Array  # M_w
    thigh_mass_kg: jax.Array  # M_t
    shank_mass_kg: jax.Array  # M_s
    foot_mass_kg: jax.Array  # M_f
    leg_length_m: jax.Array  # L
    thigh_com_along_m: jax.Array  # Y_t, below the hip
    shank_com_along_m: jax.Array  # Y_s, below the knee
    thigh_com_across_m: jax.Array  # X_t, + = forward
    shank_com_across_m: jax.Array  # X_s, + = forward
    foot_length_m: jax.Array  # L_f
    torso_load_kg: jax.Array  # extra mass carried at the torso's centre (§5.3); 0 when evolving

    @property
    def waist_radius_m(self):
        return self.leg_length_m / 3.0

    @property
    def torso_length_m(self):
        return 2.0 * self.leg_length_m + self.waist_radius_m / 2.0

    @property
    def torso_mass_kg(self):
        return TORSO_MASS_RATIO * self.waist_mass_kg

    def total_mass_kg(self):
        legs = 2.0 * (self.thigh_mass_kg + self.shank_mass_kg + self.foot_mass_kg)
        return self.waist_mass_kg + self.torso_mass_kg + self.torso_load_kg + legs

    def standing_hip_height_m(self):
        return 2.0 * self.leg_length_m + ANKLE_HEIGHT_M + FOOT_RADIUS_M


def from_genes(genes: jax.Array) -> BodyParams:
    """Map `NUM_GENES` genes in [0, 1] (clipped) to a valid body; works under jit/vmap."""
    g = jnp.clip(jnp.asarray(genes, jnp.float32), 0.0, 1.0)
    lo = jnp.array([r[1] for r in GENE_TABLE], jnp.float32)
    hi = jnp.array([r[2] for r in GENE_TABLE], jnp.float32)
    v = lo + g * (hi - lo)
    leg = v[4]
    thigh = v[1]
    shank = thigh * v[2]
    return BodyParams(
        waist_mass_kg=v[0],
        thigh_mass_kg=thigh,
        shank_mass_kg=shank,
        foot_mass_kg=shank * v[3],
        leg_length_m=leg,
        thigh_com_along_m=v[5] * leg,
        shank_com_along_m=v[6] * leg,
        thigh_com_across_m=v[7] * leg,
        shank_com_across_m=v[8] * leg,
        foot_length_m=v[9],
        torso_load_kg=jnp.zeros((), jnp.float32),
    )


def nominal_genes() -> np.ndarray:
    """Genes of the nominal body (≈1 m tall, 42 kg, 32 kg in waist + torso)."""
    return np.array([(r[4] - r[1]) / (r[2] - r[1]) for r in GENE_TABLE], np.float32)


def nominal() -> BodyParams:
    """The nominal body of §5.3."""
    return from_genes(jnp.asarray(nominal_genes()))


def sample(key: jax.Array) -> BodyParams:
    """A random valid body, uniform in gene space."""
    return from_genes(jax.random.uniform(key, (NUM_GENES,)))


def perturb(key: jax.Array, params: BodyParams, e: jax.Array) -> BodyParams:
    """Internal noise of equation (3): p ← p + p·(rand − 0.5)·2·e for every body parameter."""
    leaves, treedef = jax.tree.flatten(params)
    keys = jax.random.split(key, len(leaves))
    noisy = [p + p * (jax.random.uniform(k, jnp.shape(p)) - 0.5) * 2.0 * e for p, k in
             zip(leaves, keys, strict=True)]  # fmt: skip
    return jax.tree.unflatten(treedef, noisy)


# --- Mass properties (shared by to_mjcf and apply, so both sides use one formula) -------------


def _segment_props(p: BodyParams):
    """(mass, inertial pos, diagonal inertia) of torso, thigh, shank, foot; numpy or jax leaves."""
    L = p.leg_length_m
    W = L / 3.0
    T = 2.0 * L + W / 2.0
    mw, mt = p.waist_mass_kg, TORSO_MASS_RATIO * p.waist_mass_kg
    ml = p.torso_load_kg
    # torso body = waist sphere at the hip + torso rod from the hip up + load at the rod's centre
    m_body = mw + mt + ml
    zc = (mt + ml) * (T / 2.0) / m_body
    rod_perp = mt * T**2 / 12.0
    i_w = 0.4 * mw * W**2
    i_perp = i_w + mw * zc**2 + rod_perp + (mt + ml) * (T / 2.0 - zc) ** 2
    i_axial = i_w + 0.5 * mt * TORSO_RADIUS_M**2
    torso = (m_body, (0.0 * L, 0.0 * L, zc), (i_perp, i_perp, i_axial))

    def rod(m, length, radius, along, across):
        perp = m * length**2 / 12.0
        return m, (across, 0.0 * L, -along), (perp, perp, 0.5 * m * radius**2)

    thigh = rod(p.thigh_mass_kg, L, THIGH_RADIUS_M, p.thigh_com_along_m, p.thigh_com_across_m)
    shank = rod(p.shank_mass_kg, L, SHANK_RADIUS_M, p.shank_com_along_m, p.shank_com_across_m)
    lf, mf = p.foot_length_m, p.foot_mass_kg
    foot_x = lf * (0.5 - HEEL_FRACTION)
    f_perp = mf * lf**2 / 12.0
    foot = (mf, (foot_x, 0.0 * L, -ANKLE_HEIGHT_M + 0.0 * L),
            (0.5 * mf * FOOT_RADIUS_M**2, f_perp, f_perp))  # fmt: skip
    return torso, thigh, shank, foot


def _geom_layout(p: BodyParams):
    """(pos, size) of each non-floor geom in its body frame, in GEOM_NAMES order."""
    L = p.leg_length_m
    W = L / 3.0
    T = 2.0 * L + W / 2.0
    z = 0.0 * L
    lf = p.foot_length_m
    foot = (
        (lf * (0.5 - HEEL_FRACTION), z, z - ANKLE_HEIGHT_M),
        (FOOT_RADIUS_M + z, lf / 2 - FOOT_RADIUS_M),
    )
    leg = [
        ((z, z, -L / 2), (THIGH_RADIUS_M + z, L / 2)),
        ((z, z, -L / 2), (SHANK_RADIUS_M + z, L / 2)),
        foot,
    ]
    return [((z, z, z), (W,)), ((z, z, T / 2), (TORSO_RADIUS_M + z, T / 2))] + leg + leg


# --- MJCF -----------------------------------------------------------------------------------


def _f(x) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.atleast_1d(np.asarray(x, np.float64)))


def to_mjcf(params: BodyParams) -> str:
    """MJCF of one body; `mujoco.MjModel.from_xml_string` compiles it."""
    p = jax.tree.map(lambda a: np.asarray(a, np.float64), params)
    torso, thigh, shank, foot = _segment_props(p)
    geoms = _geom_layout(p)
    L = float(p.leg_length_m)

    def inertial(props):
        m, pos, inert = props
        return f'<inertial pos="{_f(pos)}" mass="{_f(m)}" diaginertia="{_f(inert)}"/>'

    def capsule(name, pos_size, quat="1 0 0 0", contact=False):
        pos, size = pos_size
        c = ' contype="0" conaffinity="1"' if contact else ""
        return (f'<geom name="{name}" type="capsule" pos="{_f(pos)}" size="{_f(size)}" '
                f'quat="{quat}"{c}/>')  # fmt: skip

    def leg(side, y, g0):
        return f"""
      <body name="thigh_{side}" pos="0 {y} 0">
        <joint name="hip_{side}" axis="0 -1 0" range="{_f(HIP_RANGE_RAD)}"/>
        {inertial(thigh)}
        {capsule("thigh_" + side, geoms[g0])}
        <body name="shank_{side}" pos="0 0 {-L:.9g}">
          <joint name="knee_{side}" axis="0 1 0" range="{_f(KNEE_RANGE_RAD)}"/>
          {inertial(shank)}
          {capsule("shank_" + side, geoms[g0 + 1])}
          <body name="foot_{side}" pos="0 0 {-L:.9g}">
            <joint name="ankle_{side}" axis="0 -1 0" range="{_f(ANKLE_RANGE_RAD)}"/>
            {inertial(foot)}
            {capsule("foot_" + side, geoms[g0 + 2], "0.70710678 0 0.70710678 0", True)}
          </body>
        </body>
      </body>"""

    acts = "\n".join(
        f'    <motor name="{j}_{s}" joint="{j}_{s}" gear="1"/>'
        for s in ("l", "r")
        for j in LEG_JOINTS
    )
    return f"""<mujoco model="tango_biped">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{TIMESTEP_S}" iterations="{SOLVER_ITERATIONS}"
          ls_iterations="{LS_ITERATIONS}" solver="Newton" cone="pyramidal" integrator="Euler"/>
  <default>
    <geom contype="0" conaffinity="0" condim="3" friction="1 0.005 0.0001"/>
    <joint type="hinge" armature="{JOINT_ARMATURE_KGM2}" damping="{JOINT_DAMPING_NMS}"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="1" conaffinity="0"/>
    <body name="torso" pos="0 0 {_f(p.standing_hip_height_m())}">
      <joint name="root_x" type="slide" axis="1 0 0" armature="0" damping="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" armature="0" damping="0"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0" armature="0" damping="0"/>
      {inertial(torso)}
      <geom name="waist" type="sphere" pos="{_f(geoms[0][0])}" size="{_f(geoms[0][1])}"/>
      {capsule("torso", geoms[1])}{leg("l", HIP_HALF_WIDTH_M, 2)}{leg("r", -HIP_HALF_WIDTH_M, 5)}
    </body>
  </worldbody>
  <actuator>
{acts}
  </actuator>
</mujoco>
"""


@functools.lru_cache(maxsize=1)
def base_mj_model() -> mujoco.MjModel:
    """The nominal body compiled by MuJoCo (host side; for native-MuJoCo baselines and tests)."""
    with jax.ensure_compile_time_eval():  # concrete even when first called inside a jit trace
        return mujoco.MjModel.from_xml_string(to_mjcf(nominal()))


@functools.lru_cache(maxsize=1)
def base_model() -> mjx.Model:
    """The nominal body as an MJX model, built once."""
    with jax.ensure_compile_time_eval():
        # A local device: mjx's default, jax.devices()[0], belongs to process 0 in a multi-host
        # run (the same device on a single host).
        return mjx.put_model(base_mj_model(), device=jax.local_devices()[0])


# --- apply ----------------------------------------------------------------------------------


def _derived_constants(m: mjx.Model) -> dict:
    """What MuJoCo's setConst computes at qpos0 from masses and geometry, in JAX."""
    d = mjx.make_data(m)
    d = d.replace(qpos=jnp.asarray(m.qpos0, jnp.float32))
    d = mjx_smooth.kinematics(m, d)
    d = mjx_smooth.com_pos(m, d)
    d = mjx_smooth.crb(m, d)
    M = mjx_support.full_m(m, d)
    Minv = jnp.linalg.inv(M)
    diag_minv = jnp.diagonal(Minv)

    def body_w(b):
        jacp, jacr = mjx_support.jac(m, d, d.xipos[b], b)  # (nv, 3) each
        J = jnp.concatenate([jacp.T, jacr.T])  # (6, nv)
        A = J @ Minv @ J.T
        dg = jnp.diagonal(A)
        return jnp.stack([dg[:3].sum() / 3.0, dg[3:].sum() / 3.0])

    body_invweight0 = jnp.concatenate([jnp.zeros((1, 2)), jax.vmap(body_w)(jnp.arange(1, m.nbody))])
    # every actuator is a gear-1 motor on one hinge: acc0 = |M^-1 e_dof|
    act_dof = np.asarray(m.jnt_dofadr)[np.asarray(m.actuator_trnid)[:, 0]]
    acc0 = jnp.linalg.norm(Minv[:, act_dof], axis=0)
    diag_m = jnp.diagonal(M)
    return dict(
        body_invweight0=body_invweight0,
        dof_invweight0=diag_minv,
        dof_M0=diag_m,
        actuator_acc0=acc0,
        meaninertia=diag_m.mean(),
    )


def apply(model: mjx.Model, params: BodyParams) -> mjx.Model:
    """The MJX model of `params`: pure, jit- and vmap-able (`vmap(apply, in_axes=(None, 0))`).

    Sets masses, inertias, body/inertial/geom positions, geom sizes, and the compiler-derived
    constants (body_subtreemass, body/dof_invweight0, dof_M0, actuator_acc0, geom_rbound,
    geom_aabb, stat.meaninertia, stat.meanmass).
    """
    f32 = jnp.float32
    torso, thigh, shank, foot = _segment_props(params)
    segs = [torso, thigh, shank, foot, thigh, shank, foot]
    vec = lambda t: jnp.stack([jnp.asarray(v, f32) for v in t])  # noqa: E731
    body_mass = jnp.concatenate([jnp.zeros(1, f32), vec([s[0] for s in segs])])
    body_ipos = jnp.concatenate([jnp.zeros((1, 3), f32), jnp.stack([vec(s[1]) for s in segs])])
    body_inertia = jnp.concatenate([jnp.zeros((1, 3), f32), jnp.stack([vec(s[2]) for s in segs])])
    L = jnp.asarray(params.leg_length_m, f32)
    z = jnp.zeros((), f32)
    down = jnp.stack([z, z, -L])
    hip = jnp.asarray(params.standing_hip_height_m(), f32)
    w = jnp.asarray(HIP_HALF_WIDTH_M, f32)
    body_pos = jnp.stack(
        [jnp.zeros(3, f32), jnp.stack([z, z, hip]), jnp.stack([z, w, z]), down, down,
         jnp.stack([z, -w, z]), down, down]
    )  # fmt: skip

    layout = _geom_layout(params)
    geom_pos = jnp.asarray(model.geom_pos).at[1:].set(jnp.stack([vec(g[0]) for g in layout]))
    size_rows = [jnp.concatenate([vec(g[1]), jnp.zeros(3 - len(g[1]), f32)]) for g in layout]
    geom_size = jnp.asarray(model.geom_size).at[1:].set(jnp.stack(size_rows))
    # bounding sphere and local box: sphere r; capsule r + half-length (box r, r, r + h)
    rb = [s[0] if len(g[1]) == 1 else s[0] + s[1] for g, s in zip(layout, size_rows, strict=True)]
    geom_rbound = jnp.asarray(model.geom_rbound).at[1:].set(jnp.stack(rb))
    half = [jnp.stack([s[0], s[0], s[0] + (s[1] if len(g[1]) > 1 else 0.0)])
            for g, s in zip(layout, size_rows, strict=True)]  # fmt: skip
    geom_aabb = jnp.asarray(model.geom_aabb).at[1:, 3:].set(jnp.stack(half))

    parent = np.asarray(model.body_parentid)
    subtree = body_mass
    for b in range(model.nbody - 1, 0, -1):  # static tree: unrolled at trace time
        subtree = subtree.at[parent[b]].add(subtree[b])

    m = model.replace(
        body_mass=body_mass,
        body_ipos=body_ipos,
        body_inertia=body_inertia,
        body_pos=body_pos,
        body_subtreemass=subtree,
        geom_pos=geom_pos,
        geom_size=geom_size,
        geom_rbound=geom_rbound,
        geom_aabb=geom_aabb,
    )
    c = _derived_constants(m)
    stat = m.stat.replace(meaninertia=c.pop("meaninertia"), meanmass=body_mass[1:].mean())
    return m.replace(stat=stat, **c)
