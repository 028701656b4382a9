"""A rigid block with a square hole and an entry funnel, built from boxes (for the peg-in-hole task)."""

from __future__ import annotations

import numpy as np

from fpgym.plant.scene import ContactParams

HOLE_BODY = "workpiece"


def hole_geoms(
    half_width_m: float, depth_m: float, outer_half_m: float = 0.05, funnel_m: float = 0.003, plate_m: float = 0.001
) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]]:
    """The boxes ``(name, pos, half_size, euler)`` in the hole frame (origin at the top centre of the hole, z up
    along its axis): four walls, a bottom, and four 45° funnel plates rising ``funnel_m`` above the top."""
    w, d, o, c, t = half_width_m, depth_m, outer_half_m, funnel_m, plate_m
    side = (o - w) / 2
    boxes = [
        ("hole_wall_xp", (w + side, 0.0, -d / 2), (side, o, d / 2), (0.0, 0.0, 0.0)),
        ("hole_wall_xn", (-w - side, 0.0, -d / 2), (side, o, d / 2), (0.0, 0.0, 0.0)),
        ("hole_wall_yp", (0.0, w + side, -d / 2), (w, side, d / 2), (0.0, 0.0, 0.0)),
        ("hole_wall_yn", (0.0, -w - side, -d / 2), (w, side, d / 2), (0.0, 0.0, 0.0)),
        ("hole_bottom", (0.0, 0.0, -d - 0.005), (o, o, 0.005), (0.0, 0.0, 0.0)),
    ]
    half_len = c * np.sqrt(2) / 2
    s = t / np.sqrt(2)  # centre of a plate sits behind its face by the half thickness
    for sign, name in ((1, "xp"), (-1, "xn")):
        boxes.append(
            (
                f"hole_funnel_{name}",
                (sign * (w + c / 2 + s), 0.0, c / 2 - s),
                (half_len, w + c, t),
                (0.0, -sign * np.pi / 4, 0.0),
            )
        )
    for sign, name in ((1, "yp"), (-1, "yn")):
        boxes.append(
            (
                f"hole_funnel_{name}",
                (0.0, sign * (w + c / 2 + s), c / 2 - s),
                (w + c, half_len, t),
                (sign * np.pi / 4, 0.0, 0.0),
            )
        )
    return boxes


FIXTURE_JOINTS = ("fixture_x", "fixture_y", "fixture_z", "fixture_ry")


def hole_body_xml(
    center: tuple[float, float, float],
    half_width_m: float,
    depth_m: float,
    stiffness_n_per_m: float = 300.0,
    damping_n_s_per_m: float = 2.0,
    rot_stiffness_nm_per_rad: float = 100.0,
    rot_damping_nms_per_rad: float = 0.05,
    fixture: bool = True,
) -> str:
    """The block on a compliant fixture: springs along x, y, z [N/m] and about y [N·m/rad] (the thesis'
    position-based PI laws need a compliant environment: k_e·(K_P + K_I T) ≲ 1, ``docs/position_force.md``, "Gain
    units and stability"), weightless
    (gravity-compensated). Its rest pose (position and tilt) is set per episode through the springs' reference
    positions (:meth:`fpgym.plant.irb140.Irb140Plant.place_workpiece`). With ``fixture=False`` the block is
    rigid and static."""
    geoms = "".join(
        f'<geom name="{n}" type="box" pos="{p[0]:.17g} {p[1]:.17g} {p[2]:.17g}" '
        f'size="{h[0]:.17g} {h[1]:.17g} {h[2]:.17g}" '
        f'euler="{e[0]:.17g} {e[1]:.17g} {e[2]:.17g}" material="workpiece" mass="0.01" contype="0" conaffinity="0"/>'
        for n, p, h, e in hole_geoms(half_width_m, depth_m)
    )
    k, c, kr, cr = stiffness_n_per_m, damping_n_s_per_m, rot_stiffness_nm_per_rad, rot_damping_nms_per_rad
    joints = "".join(
        f'<joint name="{name}" type="{kind}" axis="{axis}" stiffness="{stiff:.17g}" damping="{damp:.17g}" '
        f'springref="0"/>'
        for name, kind, axis, stiff, damp in (
            ("fixture_x", "slide", "1 0 0", k, c),
            ("fixture_y", "slide", "0 1 0", k, c),
            ("fixture_z", "slide", "0 0 1", k, c),
            ("fixture_ry", "hinge", "0 1 0", kr, cr),
        )
    )
    site = '<site name="workpiece_top" size="0.002" group="5"/>'  # the mouth's centre; z = the hole's axis, out
    if not fixture:
        return f'<body name="{HOLE_BODY}" pos="{center[0]:.17g} {center[1]:.17g} {center[2]:.17g}">{geoms}{site}</body>'
    return (
        f'<body name="{HOLE_BODY}" pos="{center[0]:.17g} {center[1]:.17g} {center[2]:.17g}" gravcomp="1">'
        f"{joints}{geoms}{site}</body>"
    )


def hole_pairs_xml(contact: ContactParams, half_width_m: float, depth_m: float) -> str:
    """One contact ``<pair>`` of the peg with every box of the block."""
    base = contact.pair_xml()
    rows = []
    for name, *_ in hole_geoms(half_width_m, depth_m):
        rows.append(
            base.replace('name="tool_workpiece"', f'name="peg_{name}"').replace(
                'geom2="workpiece_top"', f'geom2="{name}"'
            )
        )
    return "\n".join(rows)


def hole_scene_placeholders(
    workpiece_center_xy: tuple[float, float],
    surface_z_m: float,
    hole: tuple[float, float],
    contact: ContactParams,
    **fixture: float | bool,
) -> dict[str, str]:
    """The scene-template placeholders ``hole`` and ``hole_pairs`` of a square hole ``(half width, depth)`` [m]
    whose top centre is the surface point; ``fixture`` goes to :func:`hole_body_xml`."""
    cx, cy = workpiece_center_xy
    return {
        "hole": hole_body_xml((cx, cy, surface_z_m), *hole, **fixture),
        "hole_pairs": hole_pairs_xml(contact, *hole),
    }
