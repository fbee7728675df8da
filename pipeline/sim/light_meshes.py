"""Fewer triangles for the meshes that are only looked at, so that CPU rendering is cheaper.

On the CPU (Mesa's llvmpipe) a 64 px frame costs what its triangles cost: the can scene draws
~170,000 visual-mesh faces per camera (the Panda's links and the pedestal are ~96 % of them),
and hiding them makes a frame ~10x cheaper (measured). `simplify` rewrites, in a compiled
`MjModel`, every mesh that only visual geoms use (group 1, no collisions, no texture) as a
quadric-decimated copy with `detail` of its faces (fast-simplification, deterministic), and
`upload` sends the new meshes to a render context.

Physics cannot see the change: those geoms never collide (contype = conaffinity = 0), and
their mass and inertia were computed when the model was compiled, from the full mesh. Only
frames change (tests/sim/test_light_meshes.py pins both).
"""

from __future__ import annotations

import mujoco
import numpy as np

MIN_FACES = 500  # meshes smaller than this are left as they are: nothing to gain


def visual_only_meshes(model) -> list[int]:
    """Mesh ids whose every geom is a visual one: group 1, no contacts, no textured material."""
    users: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            users.setdefault(int(model.geom_dataid[g]), []).append(g)

    def visual(g: int) -> bool:
        mat = model.geom_matid[g]
        untextured = mat < 0 or bool((model.mat_texid[mat] < 0).all())
        return model.geom_group[g] == 1 and model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 and untextured

    return sorted(m for m, geoms in users.items() if all(visual(g) for g in geoms))


def _vertex_normals(vert: np.ndarray, face: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (the decimated vertices are new, so are their normals)."""
    tri = vert[face]
    area_normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal = np.zeros_like(vert)
    for corner in range(3):
        np.add.at(normal, face[:, corner], area_normal)
    return normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)


def simplify(model, detail: float) -> tuple[int, int]:
    """Decimate `model`'s visual-only meshes in place to `detail` (0, 1] of their faces;
    returns the faces drawn before and after. `detail` 1 leaves the model untouched."""
    if not 0 < detail <= 1:
        raise ValueError(f"mesh detail must be in (0, 1], got {detail}")
    if detail == 1:
        return 0, 0
    import fast_simplification

    before = after = 0
    for m in visual_only_meshes(model):
        n_face = int(model.mesh_facenum[m])
        if n_face < MIN_FACES:
            continue
        adr = (model.mesh_vertadr, model.mesh_vertnum, model.mesh_faceadr, model.mesh_normaladr)
        va, nv, fa, na = (int(x[m]) for x in adr)
        vert, face = fast_simplification.simplify(
            model.mesh_vert[va : va + nv], model.mesh_face[fa : fa + n_face], target_reduction=1.0 - detail
        )
        if len(vert) > min(nv, int(model.mesh_normalnum[m])):
            continue  # cannot happen for a decimation; kept full rather than write past the mesh's slots
        # the smaller mesh goes into the first slots of the full one's ranges
        model.mesh_vert[va : va + len(vert)] = vert
        model.mesh_normal[na : na + len(vert)] = _vertex_normals(vert.astype(np.float64), face)
        model.mesh_face[fa : fa + len(face)] = face
        model.mesh_facenormal[fa : fa + len(face)] = face
        model.mesh_vertnum[m] = model.mesh_normalnum[m] = len(vert)
        model.mesh_facenum[m] = len(face)
        model.mesh_texcoordadr[m], model.mesh_texcoordnum[m] = -1, 0  # untextured: coordinates unused
        before, after = before + n_face, after + len(face)
    return before, after


def upload(model, context) -> None:
    """Send the (decimated) meshes to an existing MuJoCo render context."""
    for m in visual_only_meshes(model):
        mujoco.mjr_uploadMesh(model, context, m)


__all__ = ["simplify", "upload", "visual_only_meshes"]
