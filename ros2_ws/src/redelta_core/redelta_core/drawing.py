"""Pictures of the robot: the whole linkage at a platform position, and its force capability.

The linkage at platform position p (base frame, m; docs/model.md, "Conventions"), per arm i
with u_i = (cos a_i, sin a_i, 0) and the joint axis t_i = (-sin a_i, cos a_i, 0):

    shoulder  A_i = r_b u_i,      elbow  B_i = A_i + l1 (cos q_i u_i - sin q_i z),
    attachment C_i = p + r_p u_i, rods   B_i +- (w_i / 2) t_i  ->  C_i +- (w_i / 2) t_i,

q = inverse kinematics of p and w_i the parallelogram width: the two rods of a parallelogram
are parallel, of length l2, and keep the platform's orientation.  The force capability is the
zonotope Z(p) = {J^T tau : tau_min <= tau <= tau_max}, here as the convex hull of its 2^n
corners (a triangle mesh), the independent route to the facets of
:func:`redelta_core.capability.wrench_halfspaces`.
"""

from dataclasses import dataclass

import numpy as np

#: The platform position of the pictures when none is given, m (mid-workspace).
DEFAULT_POSE = (0.0, 0.0, -0.775)


@dataclass(frozen=True)
class Linkage:
    """The points of the linkage, base frame, m: shoulders, elbows, attachments (n, 3),
    rods (n, 2, 2, 3) [arm, rod, end (elbow, platform)], platform (3,), q (n,) rad."""

    shoulders: np.ndarray
    elbows: np.ndarray
    attachments: np.ndarray
    rods: np.ndarray
    platform: np.ndarray
    q: np.ndarray


def linkage(robot, position):
    """:class:`Linkage` of ``robot`` at platform ``position`` (3,) m; raises UnreachableError."""
    p = np.asarray(position, dtype=float)
    q = robot.inverse_kinematics(p)
    cos, sin = np.cos(robot.angles), np.sin(robot.angles)
    radial = np.stack([cos, sin, np.zeros(robot.n)], axis=1)
    axis = np.stack([-sin, cos, np.zeros(robot.n)], axis=1)
    shoulders = robot.base_radius[:, None] * radial
    elbows = robot.elbow_positions(q)
    attachments = p + robot.platform_radius[:, None] * radial
    offset = 0.5 * robot.parallelogram_width[:, None] * axis                 # (n, 3)
    rods = np.stack([np.stack([elbows + side * offset, attachments + side * offset], axis=1)
                     for side in (1.0, -1.0)], axis=1)
    return Linkage(shoulders, elbows, attachments, rods, p, q)


def capability_mesh(robot, position):
    """The zonotope Z(p) as (vertices (v, 3) N, triangles (t, 3) vertex indices), the convex
    hull of the 2^n torque-box corners mapped by J^T (scipy's Qhull)."""
    from itertools import product

    from scipy.spatial import ConvexHull
    jac = robot.jacobian(np.asarray(position, dtype=float))                  # (n, 3)
    corners = np.array(list(product(*zip(robot.torque_min, robot.torque_max))))
    hull = ConvexHull(corners @ jac)
    used = np.unique(hull.simplices)
    index = {old: new for new, old in enumerate(used)}
    return hull.points[used], np.vectorize(index.get)(hull.simplices)


def draw_robot(robot, position=DEFAULT_POSE, capability=False, path=None, scale=None):
    """A 3-D picture of ``robot`` at ``position``: the base and its motors, upper arms, both
    rods of every parallelogram, the platform; with ``capability`` the force zonotope drawn
    around the platform at ``scale`` m per N (default: its largest extent 0.45 m).  Saves to
    ``path`` when given; returns the figure."""
    from .study import _pyplot
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    link = linkage(robot, position)
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection='3d')
    ring = np.linspace(0.0, 2 * np.pi, 73)
    radius = float(np.max(robot.base_radius)) * 1.25
    ax.plot(radius * np.cos(ring), radius * np.sin(ring), 0 * ring, color='0.4', lw=1.5)
    ax.scatter(*link.shoulders.T, color='k', s=40, depthshade=False, label='motors')
    for i in range(robot.n):
        ax.plot(*np.stack([link.shoulders[i], link.elbows[i]]).T, color='tab:blue', lw=4,
                solid_capstyle='round')
        for rod in link.rods[i]:
            ax.plot(*rod.T, color='tab:gray', lw=1.2)
        ax.text(*(link.shoulders[i] * 1.15 + [0, 0, 0.02]), robot.joint_names[i], fontsize=7)
    ax.add_collection3d(Poly3DCollection([link.attachments], facecolor='tab:orange',
                                         edgecolor='k', alpha=0.9))
    title = f'{robot.name} at p = {np.round(link.platform, 4).tolist()} m'
    if capability:
        vertices, triangles = capability_mesh(robot, link.platform)
        extent = float(np.max(np.ptp(vertices, axis=0)))
        scale = 0.45 / extent if scale is None else scale
        points = link.platform + scale * vertices         # W = 0 at the platform
        ax.add_collection3d(Poly3DCollection(points[triangles], facecolor='tab:green',
                                             edgecolor='darkgreen', linewidths=0.3,
                                             alpha=0.25))
        title += f'\nforce capability (zonotope, green): 0.1 m drawn = {0.1 / scale:.0f} N'
    everything = np.concatenate([link.shoulders, link.elbows, link.attachments,
                                 [link.platform, [0.0, 0.0, 0.0]]])
    middle = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
    half = 0.55 * float(np.max(np.ptp(everything, axis=0)))
    for setter, centre in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), middle):
        setter(centre - half, centre + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set(xlabel='x (m)', ylabel='y (m)', zlabel='z (m)', title=title)
    ax.view_init(elev=18, azim=-60)
    if path is not None:
        fig.savefig(path, dpi=100)
        plt.close(fig)
    return fig
