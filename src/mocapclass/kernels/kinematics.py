"""The compiled loop of forward kinematics (:mod:`~mocapclass.body.kinematics`) beside its numpy
twin: world positions of points hung from joints, every frame."""

from __future__ import annotations

import numpy as np

from . import compiled


@compiled.njit(error_model="numpy")
def positions(values, parents, offsets, position_columns, rotation_columns, rotation_axes, needed,
               point_joints, point_offsets):
    """World positions (F, P, 3) of points hung at ``point_offsets`` from ``point_joints``: per
    frame, the joints ``needed`` in hierarchy order (a parent before its children), each joint's
    rotation its channels' turns in file order (intrinsic), its translation its position channels
    where it has them (they replace the offset), else its offset."""
    frames, joints = values.shape[0], len(parents)
    out = np.empty((frames, len(point_joints), 3))
    rotation = np.empty((joints, 3, 3))
    position = np.empty((joints, 3))
    local = np.empty((3, 3))
    for f in range(frames):
        for j in range(joints):
            if not needed[j]:
                continue
            for a in range(3):
                for b in range(3):
                    local[a, b] = 1.0 if a == b else 0.0
            for r in range(rotation_columns.shape[1]):
                column = rotation_columns[j, r]
                if column < 0:
                    break
                i = rotation_axes[j, r]
                a, b = (i + 1) % 3, (i + 2) % 3  # the plane the axis turns, right-handed
                angle = values[f, column] * (np.pi / 180.0)
                c, s = np.cos(angle), np.sin(angle)
                for row in range(3):  # local @ (turn about axis i): mixes columns a and b
                    column_a, column_b = local[row, a], local[row, b]
                    local[row, a] = column_a * c + column_b * s
                    local[row, b] = column_b * c - column_a * s
            t0, t1, t2 = offsets[j, 0], offsets[j, 1], offsets[j, 2]
            if position_columns[j, 0] >= 0:
                t0 = values[f, position_columns[j, 0]]
            if position_columns[j, 1] >= 0:
                t1 = values[f, position_columns[j, 1]]
            if position_columns[j, 2] >= 0:
                t2 = values[f, position_columns[j, 2]]
            p = parents[j]
            if p < 0:
                rotation[j] = local
                position[j, 0], position[j, 1], position[j, 2] = t0, t1, t2
                continue
            for a in range(3):
                position[j, a] = position[p, a] + rotation[p, a, 0] * t0 + rotation[p, a, 1] * t1 + rotation[p, a, 2] * t2
                for b in range(3):
                    rotation[j, a, b] = (rotation[p, a, 0] * local[0, b] + rotation[p, a, 1] * local[1, b]
                                         + rotation[p, a, 2] * local[2, b])
        for k in range(len(point_joints)):
            j = point_joints[k]
            for a in range(3):
                out[f, k, a] = position[j, a] + (rotation[j, a, 0] * point_offsets[k, 0] + rotation[j, a, 1]
                                                 * point_offsets[k, 1] + rotation[j, a, 2] * point_offsets[k, 2])
    return out


def positions_numpy(values, parents, offsets, position_columns, rotation_columns, rotation_axes, needed,
                     point_joints, point_offsets):
    """:func:`positions` over all frames at once, the same sums in the same order."""
    frames = values.shape[0]
    rotation, position = {}, {}
    for j in range(len(parents)):
        if not needed[j]:
            continue
        local = np.zeros((3, 3, frames))
        local[0, 0] = local[1, 1] = local[2, 2] = 1.0
        for r in range(rotation_columns.shape[1]):
            column = rotation_columns[j, r]
            if column < 0:
                break
            i = rotation_axes[j, r]
            a, b = (i + 1) % 3, (i + 2) % 3
            angle = values[:, column] * (np.pi / 180.0)
            c, s = np.cos(angle), np.sin(angle)
            column_a, column_b = local[:, a].copy(), local[:, b].copy()
            local[:, a] = column_a * c + column_b * s
            local[:, b] = column_b * c - column_a * s
        t = [values[:, position_columns[j, a]] if position_columns[j, a] >= 0 else np.full(frames, offsets[j, a])
             for a in range(3)]
        p = parents[j]
        if p < 0:
            rotation[j], position[j] = local, np.stack(t)
            continue
        up, at = rotation[p], position[p]
        position[j] = np.stack([at[a] + up[a, 0] * t[0] + up[a, 1] * t[1] + up[a, 2] * t[2] for a in range(3)])
        rotation[j] = np.stack([np.stack([up[a, 0] * local[0, b] + up[a, 1] * local[1, b] + up[a, 2] * local[2, b]
                                          for b in range(3)]) for a in range(3)])
    out = np.empty((frames, len(point_joints), 3))
    for k, j in enumerate(point_joints):
        o = point_offsets[k]
        for a in range(3):
            out[:, k, a] = position[j][a] + (rotation[j][a, 0] * o[0] + rotation[j][a, 1] * o[1]
                                             + rotation[j][a, 2] * o[2])
    return out
