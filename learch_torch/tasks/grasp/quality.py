"""Grasp quality and the hidden expert (docs/grasp.md).

Contacts are hard point contacts with Coulomb friction: each friction cone (coefficient mu) is approximated by
``edges`` forces on its boundary, and each force f at contact point p gives the wrench ``(f, (p - c) x f / rho)``
(c the object centre, rho its bounding radius, so torques and forces share a scale). The grasp is force-closure
when the origin lies strictly inside the convex hull of all contact wrenches; the Ferrari-Canny epsilon quality is
then the distance from the origin to the nearest facet of that hull (the L1 quality: unit total normal force),
computed with ``scipy.spatial.ConvexHull``, and 0 otherwise.

The expert prefers force-closure grasps of high epsilon, with the palm touching and the contacts centred on the
object: ``score = epsilon + palm_weight * palm + centre_weight * (1 - offset / rho)`` for grasps with at least
three contacts (palm included), with offset the distance from the contacts' centroid to the object centre. It
evaluates epsilon only on the ``candidates`` cells with most contacts (ties by centring), a batched preselection.

:func:`teleoperator_choice` is a second, smoother expert, closer to a person steering the hand in simulation
(thesis 6.5.2: "demonstrated in simulation by a human expert"): it prefers the palm flush on the object, every
finger closed onto it, contact normals that oppose each other (the inward pushes balance, a force-closure proxy
for frictional contacts) and contacts centred on the object, with no wrench hull: see its docstring.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = [
    "contact_wrenches",
    "ferrari_canny",
    "ExpertChoice",
    "expert_choice",
    "teleoperator_choice",
    "EXPERTS",
]


def contact_wrenches(
    points: np.ndarray, normals: np.ndarray, center: np.ndarray, rho: float, mu: float = 0.5, edges: int = 8
) -> np.ndarray:
    """(k * edges, 6) wrenches of the friction-cone edges at k contacts.

    Args:
        points: (k, 3) contact points.
        normals: (k, 3) outward surface normals (the hand pushes along the inward normal).
        center: (3,) torque origin; rho: torque scale (m).
        mu: friction coefficient; edges: forces per cone.
    """
    n_in = -normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.where(np.abs(n_in[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(n_in, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n_in, t1)
    phi = 2 * np.pi * np.arange(edges) / edges
    f = n_in[:, None] + mu * (
        np.cos(phi)[None, :, None] * t1[:, None] + np.sin(phi)[None, :, None] * t2[:, None]
    )
    f /= np.linalg.norm(f, axis=-1, keepdims=True)  # (k, edges, 3) unit forces
    torque = np.cross(points[:, None] - center, f) / rho
    return np.concatenate([f, torque], -1).reshape(-1, 6)


def ferrari_canny(
    points: np.ndarray, normals: np.ndarray, center: np.ndarray, rho: float, mu: float = 0.5, edges: int = 8
) -> float:
    """Ferrari-Canny epsilon of a grasp: distance from the origin to the wrench hull's boundary, 0 if the origin
    is not strictly inside (not force-closure) or the wrenches do not span the 6-D wrench space."""
    if len(points) < 2:
        return 0.0
    W = contact_wrenches(
        np.asarray(points, float), np.asarray(normals, float), np.asarray(center, float), rho, mu, edges
    )
    if np.linalg.matrix_rank(W, tol=1e-9) < 6:
        return 0.0
    try:
        hull = ConvexHull(W)
    except QhullError:
        return 0.0
    offsets = hull.equations[:, -1]  # facet: normal . x + offset <= 0 inside, |normal| = 1
    return float(-offsets.max()) if np.all(offsets < -1e-12) else 0.0


class ExpertChoice:
    """The expert's decision for one object and approach.

    Attributes:
        cell: the chosen cell.
        epsilon: (C,) epsilon of the evaluated cells (NaN where not evaluated).
        score: (C,) expert scores (-inf where not a candidate).
    """

    def __init__(self, cell: int, epsilon: np.ndarray, score: np.ndarray) -> None:
        self.cell, self.epsilon, self.score = cell, epsilon, score


def grasp_contacts(contact: np.ndarray, points: np.ndarray, normals: np.ndarray, cell: int):
    """The touching contacts (palm and fingers) of one cell: ((k, 3) points, (k, 3) normals)."""
    m = contact[cell]
    return points[cell][m], normals[cell][m]


def contact_arrays(grasps) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(C, 4) bool contacts, (C, 4, 3) float64 contact points and normals of a
    :class:`~learch_torch.tasks.grasp.controller.GraspSet`, as NumPy arrays."""
    return (
        grasps.contact.cpu().numpy(),
        grasps.contact_points.double().cpu().numpy(),
        grasps.contact_normals.double().cpu().numpy(),
    )


def centroid_offset(contact: np.ndarray, points: np.ndarray, center: np.ndarray, rho: float) -> np.ndarray:
    """(C,) distance from the object centre to the centroid of each cell's touching contacts, over ``rho``
    (the distance to the centre itself for a cell without contacts)."""
    count = contact.sum(1)
    centroid = np.where(contact[..., None], points, 0.0).sum(1) / np.maximum(count, 1)[:, None]
    return np.linalg.norm(centroid - center, axis=1) / rho


def cell_epsilon(grasps, cell: int, center: np.ndarray, rho: float, mu: float = 0.5) -> float:
    """Epsilon quality of one cell of a :class:`~learch_torch.tasks.grasp.controller.GraspSet`."""
    p, n = grasp_contacts(*contact_arrays(grasps), cell)
    return ferrari_canny(p, n, center, rho, mu) if len(p) else 0.0


def expert_choice(
    grasps,
    center: np.ndarray,
    rho: float,
    mu: float = 0.5,
    palm_weight: float = 0.05,
    centre_weight: float = 0.05,
    candidates: int = 400,
) -> ExpertChoice:
    """The hidden expert's cell for one object and approach (see the module docstring)."""
    contact, pts, nrm = contact_arrays(grasps)
    C = contact.shape[0]
    count = contact.sum(1)
    centring = 1.0 - centroid_offset(contact, pts, center, rho)
    eligible = np.flatnonzero(count >= 3)
    order = eligible[np.lexsort((-centring[eligible], -count[eligible]))][:candidates]
    eps = np.full(C, np.nan)
    score = np.full(C, -np.inf)
    for c in order:  # candidates only: one qhull call each
        m = contact[c]
        eps[c] = ferrari_canny(pts[c][m], nrm[c][m], center, rho, mu)
        score[c] = eps[c] + palm_weight * contact[c, 0] + centre_weight * centring[c]
    if not np.isfinite(
        score
    ).any():  # nothing touches with three contacts: the most centred grasp with most contacts
        score = count + 0.1 * centring
    return ExpertChoice(int(np.argmax(score)), eps, score)


def teleoperator_choice(
    grasps,
    center: np.ndarray,
    rho: float,
    mu: float = 0.5,
    palm_weight: float = 1.0,
    finger_weight: float = 1.0,
    balance_weight: float = 2.0,
    centre_weight: float = 0.5,
    closing_weight: float = 0.5,
    closing_limit: float = 2.44,
) -> ExpertChoice:
    """A teleoperator-like expert: the cell of highest

    ``palm_weight * palm + finger_weight * fingers - balance_weight * |sum_k n_k| / k
    - centre_weight * offset / rho - closing_weight * mean closing / closing_limit``

    over the touching groups k (palm and fingers 1-3) with outward contact normals n_k: palm contact, the number
    of fingers touching, how well the contact normals cancel (0 when the inward pushes balance, 1 when all push
    the same way), the offset of the contacts' centroid from the object centre, and how far the fingers had to
    curl before touching (a wrap with the pads rather than the tips curled in). Every term is a smooth function
    of the contacts, computed batched over all cells (no qhull); ``epsilon`` holds NaN (not evaluated) and
    ``mu`` is unused (kept for the expert interface).
    """
    del mu
    touching, pts, nrm = contact_arrays(grasps)
    contact = touching.astype(float)  # (C, 4)
    closing = grasps.actuated.double().cpu().numpy()[:, 1:] / closing_limit  # (C, 3)
    count = contact.sum(1)
    balance = np.linalg.norm((nrm * contact[..., None]).sum(1), axis=1) / np.maximum(count, 1)
    offset = centroid_offset(touching, pts, center, rho)
    score = (
        palm_weight * contact[:, 0]
        + finger_weight * contact[:, 1:].sum(1)
        - balance_weight * balance
        - centre_weight * offset
        - closing_weight * closing.mean(1)
    )
    score = np.where(count > 0, score, -np.inf)
    return ExpertChoice(int(np.argmax(score)), np.full(len(score), np.nan), score)


EXPERTS = {"ferrari_canny": expert_choice, "teleoperator": teleoperator_choice}
