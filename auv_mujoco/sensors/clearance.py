"""Check that a site rangefinder can never hit a geom of its own vehicle.

MuJoCo's rangefinder ignores only the geoms of the body carrying the site; it has no group filter. The other
bodies of the vehicle (fins, planes) move on joints, so each of their geoms is bounded by a sphere swept about the
first joint anchor below the vehicle's root (radius: the joint chain's lengths plus the geom's bounding radius),
and every ray segment, up to its cutoff, must miss every such sphere. A cheap, conservative test (the rays from a
bow mount all point ahead of the hull, so the tail fins are far from them), done once when a reader is built.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


def reference_data(model: mujoco.MjModel) -> mujoco.MjData:
    """Fresh data at keyframe 0 (else ``qpos0``) with kinematics computed."""
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_kinematics(model, data)
    return data


def swept_spheres(model: mujoco.MjModel, data: mujoco.MjData, root: int, exclude_body: int):
    """``(geom ids, centres (n, 3), radii (n,))`` bounding every geom of the tree under ``root`` in any joint state,
    except the geoms of ``exclude_body`` (those MuJoCo's rangefinder skips)."""
    ids, centres, radii = [], [], []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b == exclude_body or int(model.body_rootid[b]) != root or b == 0:
            continue
        anchors, slide = [], 0.0
        while b != root:  # collect the joints between the geom and the root, bottom-up
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                    slide += float(np.abs(model.jnt_range[j]).max()) if model.jnt_limited[j] else math.inf
                elif model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
                    anchors.append(data.xanchor[j].copy())
            b = int(model.body_parentid[b])
        points = anchors[::-1] + [data.geom_xpos[g]]
        lengths = sum(float(np.linalg.norm(p - q)) for p, q in zip(points[1:], points[:-1]))
        ids.append(g)
        centres.append(points[0])
        radii.append(lengths + slide + float(model.geom_rbound[g]))
    return np.array(ids, int), np.array(centres).reshape(-1, 3), np.array(radii)


def check(model: mujoco.MjModel, data: mujoco.MjData, site_ids, lengths, names) -> None:
    """Raise ``ValueError`` if the ray of a site (its +z, up to ``lengths`` m) may reach a geom of its vehicle."""
    site_ids = np.asarray(site_ids, int)
    body = int(model.site_bodyid[site_ids[0]])
    geoms, centres, radii = swept_spheres(model, data, int(model.body_rootid[body]), body)
    if geoms.size == 0:
        return
    origins = data.site_xpos[site_ids]
    dirs = data.site_xmat[site_ids].reshape(-1, 3, 3)[:, :, 2]
    rel = centres[None, :, :] - origins[:, None, :]                       # (rays, geoms, 3)
    t = np.clip(np.einsum("rgk,rk->rg", rel, dirs), 0.0, np.asarray(lengths, float)[:, None])
    gap = np.linalg.norm(rel - t[..., None] * dirs[:, None, :], axis=-1) - radii[None, :]
    for r, g in zip(*np.nonzero(gap <= 0.0)):
        geom = geoms[g]
        gname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom)) or f"#{geom}"
        bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[geom]))
        raise ValueError(f"ray '{names[r]}' may hit the vehicle's own geom '{gname}' (body '{bname}'); mount it "
                         "where its rays clear the vehicle (e.g. at the bow)")
