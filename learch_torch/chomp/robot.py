"""An arm loaded with pytorch-kinematics, with batched forward kinematics of its body points.

The URDF is parsed by pytorch-kinematics (``pk.build_serial_chain_from_urdf``); its per-frame constant
transforms and joint axes are then held as module buffers and composed by a compact serial kernel
(:meth:`ArmRobot.link_frames`), which is differentiable by autograd and follows the input's dtype and device.
``backend="pk"`` runs pytorch-kinematics' own forward kinematics instead (the independent collision check and
the tests use it as the oracle for the kernel).

Shapes: a configuration tensor is ``(..., m)`` with any leading batch dimensions (for CHOMP ``(B, W, m)``);
link frames are ``(..., F, 4, 4)`` and body points ``(..., P, 3)``, world (base plate) coordinates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytorch_kinematics as pk
import torch
from torch import Tensor, nn

from learch_torch.chomp.body import WAM_BODY, BodySegment, sample_segments, segments_from_config

__all__ = ["ArmRobot", "default_urdf_path"]


def _last(T: Tensor) -> Tensor:
    """Translation column of a ``(N, 3, 4)`` transform as a ``(N, 3, 4)`` tensor zero elsewhere."""
    return torch.nn.functional.pad(T[:, :, 3:], (3, 0))


def default_urdf_path() -> Path:
    """Path of the shipped WAM URDF: ``data/urdf/wam.urdf`` of a source checkout, else the copy installed
    inside the package (``learch_torch/data/urdf``)."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package.parent / "data" / "urdf" / "wam.urdf", package / "data" / "urdf" / "wam.urdf"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("the WAM URDF (data/urdf/wam.urdf) is missing from this installation")


def _matrix(transform) -> np.ndarray:
    if transform is None:
        return np.eye(4)
    return transform.get_matrix().detach().cpu().double().numpy().reshape(4, 4)


class ArmRobot(nn.Module):
    """A serial arm (revolute and fixed joints) with a body model of spheres.

    Args:
        chain: a pytorch-kinematics serial chain.
        body: body segments, ordered from the base out (default: the WAM's).
        urdf_path: where the chain came from (kept for reports).

    Attributes:
        frame_names: names of the chain's frames, root first (length F).
        joint_names: names of the movable joints (length m).
        lower, upper: joint limits ``(m,)`` buffers.
        point_radius: ``(P,)`` sphere radii of the body points, base first (capsule points carry the radius
            that makes their spheres cover the capsule).
        point_is_sphere: ``(P,)`` bool, the point belongs to a ``spheres`` segment (its sphere is body).
        capsule_start, capsule_end: ``(K, 3)`` capsule ends in their links' coordinates; ``capsule_radius``
            ``(K,)``; ``capsule_frame`` ``(K,)`` frame indices.
    """

    def __init__(
        self, chain: pk.SerialChain, body: Sequence[BodySegment] = WAM_BODY, urdf_path: str | None = None
    ):
        super().__init__()
        self.chain = chain
        self.urdf_path = None if urdf_path is None else str(urdf_path)
        frames = []
        frame = chain.find_frame(chain.get_frame_names(exclude_fixed=False)[0])  # the root
        while True:
            frames.append(frame)
            if not frame.children:
                break
            if len(frame.children) != 1:
                raise ValueError(f"frame {frame.name!r} branches; ArmRobot needs a serial chain")
            frame = frame.children[0]
        self.frame_names = [f.name for f in frames]
        offsets, axes, joint_index, names = [], [], [], []
        for f in frames:
            offsets.append(_matrix(f.link.offset) @ _matrix(f.joint.offset))
            axes.append(f.joint.axis.detach().cpu().double().numpy())
            if f.joint.joint_type == "revolute":
                joint_index.append(len(names))
                names.append(f.joint.name)
            elif f.joint.joint_type == "fixed":
                joint_index.append(-1)
            else:
                raise ValueError(
                    f"joint {f.joint.name!r} is {f.joint.joint_type}; only revolute and fixed are supported"
                )
        self.joint_names = names
        self.joint_index = joint_index
        self._z_axis = [bool(np.allclose(a, (0.0, 0.0, 1.0), atol=0.0)) for a in axes]
        self._joint_frames = torch.tensor([f for f, j in enumerate(joint_index) if j >= 0])
        self.register_buffer("offsets", torch.tensor(np.stack(offsets)))  # (F, 4, 4) T_parent_frame at q = 0
        self.register_buffer("axes", torch.tensor(np.stack(axes)))  # (F, 3) joint axes in frame coordinates
        pk_names = chain.get_joint_parameter_names()
        if list(pk_names) != names:
            raise ValueError(f"joint order {names} differs from pytorch-kinematics' {pk_names}")
        lo, hi = chain.get_joint_limits()
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError("every joint needs finite limits in the URDF")
        self.register_buffer("lower", torch.tensor(lo))
        self.register_buffer("upper", torch.tensor(hi))
        self.body = tuple(body)
        links, local, radii = sample_segments(self.body)
        unknown = sorted(set(links) - set(self.frame_names))
        if unknown:
            raise ValueError(f"body segments refer to unknown links {unknown}; links are {self.frame_names}")
        self.point_links = links
        self.register_buffer("point_frame", torch.tensor([self.frame_names.index(n) for n in links]))
        self.register_buffer("point_local", torch.tensor(local))  # (P, 3)
        self.register_buffer("point_radius", torch.tensor(radii))  # (P,)
        self.register_buffer(
            "point_is_sphere",
            torch.tensor(np.concatenate([np.full(b.points, b.shape == "spheres") for b in self.body])),
        )
        caps = [b for b in self.body if b.shape == "capsule"]
        self.register_buffer(
            "capsule_frame", torch.tensor([self.frame_names.index(b.link) for b in caps], dtype=torch.int64)
        )
        self.register_buffer(
            "capsule_start", torch.tensor([b.start for b in caps], dtype=torch.float64).view(-1, 3)
        )
        self.register_buffer(
            "capsule_end", torch.tensor([b.end for b in caps], dtype=torch.float64).view(-1, 3)
        )
        self.register_buffer("capsule_radius", torch.tensor([b.radius for b in caps], dtype=torch.float64))
        frame_of = np.array([self.frame_names.index(n) for n in links])
        H = np.zeros((len(self.frame_names), 4, len(links)))  # homogeneous local point under its frame
        H[frame_of, :3, np.arange(len(links))] = local
        H[frame_of, 3, np.arange(len(links))] = 1.0
        self.register_buffer("_homogeneous", torch.tensor(H.reshape(-1, len(links))), persistent=False)
        jf = np.array([f for f, j in enumerate(joint_index) if j >= 0])
        self.register_buffer(
            "_beyond", torch.tensor((frame_of[None, :] >= jf[:, None]).astype(float)), persistent=False
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path | None = None,
        end_link: str = "wam/hand",
        body: Sequence[BodySegment | Mapping] | None = None,
    ) -> ArmRobot:
        """Load a serial arm from a URDF with pytorch-kinematics.

        Args:
            path: URDF file (default: the shipped WAM, :func:`default_urdf_path`).
            end_link: the chain's last link.
            body: body segments as :class:`BodySegment` or mappings with the same fields, base first
                (default :data:`WAM_BODY`).
        """
        path = default_urdf_path() if path is None else Path(path)
        if not path.is_file():
            raise ValueError(f"URDF not found: {path}")
        chain = pk.build_serial_chain_from_urdf(path.read_bytes(), end_link)
        if body is None:
            segments = WAM_BODY
        elif all(isinstance(b, BodySegment) for b in body):
            segments = tuple(body)
        else:
            segments = segments_from_config(body)
        return cls(chain, segments, urdf_path=str(path))

    @property
    def dof(self) -> int:
        """Number of movable joints m."""
        return len(self.joint_names)

    @property
    def num_points(self) -> int:
        """Number of body points P."""
        return int(self.point_radius.shape[0])

    def _check(self, q: Tensor) -> None:
        if not isinstance(q, Tensor):
            raise TypeError(f"configurations must be a torch.Tensor, got {type(q).__name__}")
        if q.shape[-1:] != (self.dof,):
            raise ValueError(
                f"configurations need a last dimension of {self.dof} joints, got shape {tuple(q.shape)}"
            )
        if not q.is_floating_point():
            raise ValueError(f"configurations must be floating point, got {q.dtype}")

    def link_frames(self, q: Tensor, backend: str = "kernel") -> Tensor:
        """World transforms of every frame.

        Args:
            q: joint angles ``(..., m)``.
            backend: ``"kernel"`` (this module's serial kernel) or ``"pk"`` (pytorch-kinematics).

        Returns:
            ``T_world_frame`` of shape ``(..., F, 4, 4)``, frames in :attr:`frame_names` order.
        """
        self._check(q)
        lead = q.shape[:-1]
        qf = q.reshape(-1, self.dof)  # (N, m)
        if backend == "pk":
            chain = self.chain.to(dtype=q.dtype, device=q.device)
            fk = chain.forward_kinematics(qf, end_only=False)
            out = torch.stack([fk[name].get_matrix() for name in self.frame_names], dim=1)
        elif backend == "kernel":
            top = self._kernel(qf)  # (N, F, 3, 4)
            bottom = torch.zeros_like(top[:, :, :1, :])
            bottom[..., 3] = 1.0
            out = torch.cat([top, bottom], dim=2)
        else:
            raise ValueError(f"backend must be 'kernel' or 'pk', got {backend!r}")
        return out.reshape(*lead, len(self.frame_names), 4, 4)

    def _kernel(self, q: Tensor) -> Tensor:
        """Serial forward kinematics ``(N, m) -> (N, F, 3, 4)``: T_f = T_{f-1} @ offset_f @ Rot(axis_f, q_j).

        Only the top three rows of each transform are carried. A joint about the frame's z axis (all of the
        WAM's) turns two columns; any other axis goes through Rodrigues' formula.
        """
        offsets = self.offsets.to(dtype=q.dtype, device=q.device)
        axes = self.axes.to(dtype=q.dtype, device=q.device)
        n = q.shape[0]
        T = None
        out = []
        for f, j in enumerate(self.joint_index):
            M = offsets[f, :3].expand(n, 3, 4) if T is None else T[:, :, :3] @ offsets[f, :3] + _last(T)
            if j >= 0:
                c, s = torch.cos(q[:, j]).view(n, 1), torch.sin(q[:, j]).view(n, 1)
                if self._z_axis[f]:
                    c0, c1 = M[:, :, 0], M[:, :, 1]
                    M = torch.stack([c * c0 + s * c1, c * c1 - s * c0, M[:, :, 2], M[:, :, 3]], dim=2)
                else:
                    k = axes[f]
                    K = torch.zeros(3, 3, dtype=q.dtype, device=q.device)
                    K[0, 1], K[0, 2], K[1, 0], K[1, 2], K[2, 0], K[2, 1] = (
                        -k[2],
                        k[1],
                        k[2],
                        -k[0],
                        -k[1],
                        k[0],
                    )
                    R = torch.eye(3, dtype=q.dtype, device=q.device) + s.view(n, 1, 1) * K
                    R = R + (1.0 - c).view(n, 1, 1) * (K @ K)  # (N, 3, 3) Rodrigues
                    M = torch.cat([M[:, :, :3] @ R, M[:, :, 3:]], dim=2)
            T = M
            out.append(T)
        return torch.stack(out, dim=1)

    def body_points_planar(self, q: Tensor) -> tuple[Tensor, Tensor]:
        """Body points with coordinates first, and the frames, by the kernel (the optimiser's layout).

        Args:
            q: joint angles ``(..., m)``.

        Returns:
            ``(x, T)``: points ``(3, ..., P)`` (each coordinate a contiguous block) and frames
            ``(..., F, 3, 4)``; both differentiable with respect to ``q``.
        """
        self._check(q)
        lead, n_frames = q.shape[:-1], len(self.frame_names)
        T = self._kernel(q.reshape(-1, self.dof))  # (N, F, 3, 4)
        Tm = T.transpose(1, 2).reshape(-1, 3, n_frames * 4)  # (N, 3, F*4)
        H = self._homogeneous.to(dtype=q.dtype, device=q.device)  # (F*4, P)
        x = (Tm @ H).transpose(0, 1).reshape(3, *lead, H.shape[1])  # one product per point
        return x, T.reshape(*lead, n_frames, 3, 4)

    def body_points(self, q: Tensor, backend: str = "kernel") -> Tensor:
        """World positions of the body points.

        Args:
            q: joint angles ``(..., m)``.
            backend: as for :meth:`link_frames`.

        Returns:
            ``(..., P, 3)`` points, base first, differentiable with respect to ``q``.
        """
        if backend == "kernel":
            return self.body_points_planar(q)[0].movedim(0, -1)
        T = self.link_frames(q, backend=backend)[..., :3, :]  # (..., F, 3, 4)
        Tp = T[..., self.point_frame.to(q.device), :, :]  # (..., P, 3, 4)
        local = self.point_local.to(dtype=q.dtype, device=q.device)
        return torch.einsum("...pij,pj->...pi", Tp[..., :3], local) + Tp[..., 3]

    def reach(self) -> tuple[np.ndarray, float]:
        """A ball that holds the whole body in every configuration: ``(center (3,), radius)`` (m).

        The frames up to the first joint do not move; beyond it, by the triangle inequality, no body point is
        farther from that joint's origin than the sum of the later frames' offsets plus its own distance from
        its frame and its radius.
        """
        first = int(self._joint_frames[0])
        offsets = self.offsets.numpy()
        T = np.eye(4)
        for f in range(first + 1):
            T = T @ offsets[f]
        center = T[:3, 3]
        steps = np.array([np.linalg.norm(o[:3, 3]) if f > first else 0.0 for f, o in enumerate(offsets)])
        upto = np.cumsum(steps)  # (F,) bound on a frame origin's distance from the first joint's origin
        pf = self.point_frame.numpy()
        far = upto[pf] + np.linalg.norm(self.point_local.numpy(), axis=1) + self.point_radius.numpy()
        for f, s0, s1, r in zip(
            self.capsule_frame.numpy(),
            self.capsule_start.numpy(),
            self.capsule_end.numpy(),
            self.capsule_radius.numpy(),
            strict=True,
        ):
            far = np.append(far, upto[f] + max(np.linalg.norm(s0), np.linalg.norm(s1)) + r)
        return center, float(far.max())

    def collision_bodies(
        self, q: Tensor, backend: str = "pk"
    ) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        """The body as the dense check sees it: the spheres of ``spheres`` segments and the capsules.

        Args:
            q: joint angles ``(..., m)``.
            backend: as for :meth:`link_frames` (the check uses ``"pk"``, independent of the optimiser's kernel).

        Returns:
            ``(centers, radii, a, b, r)``: sphere centres ``(..., S, 3)`` and radii ``(S,)``, capsule ends
            ``(..., K, 3)`` each and capsule radii ``(K,)``, in the dtype and device of ``q``.
        """
        T = self.link_frames(q, backend=backend)[..., :3, :]  # (..., F, 3, 4)
        kw = {"dtype": q.dtype, "device": q.device}
        mask = self.point_is_sphere.to(q.device)
        Tp = T[..., self.point_frame.to(q.device)[mask], :, :]
        local = self.point_local.to(**kw)[mask]
        centers = torch.einsum("...pij,pj->...pi", Tp[..., :3], local) + Tp[..., 3]
        Tc = T[..., self.capsule_frame.to(q.device), :, :]  # (..., K, 3, 4)
        a = torch.einsum("...kij,kj->...ki", Tc[..., :3], self.capsule_start.to(**kw)) + Tc[..., 3]
        b = torch.einsum("...kij,kj->...ki", Tc[..., :3], self.capsule_end.to(**kw)) + Tc[..., 3]
        return centers, self.point_radius.to(**kw)[mask], a, b, self.capsule_radius.to(**kw)

    def points_vjp_planar(self, frames: Tensor, points: Tensor, forces: Tensor) -> Tensor:
        """Sum of ``J_p(q)^T f_p`` over the body points: the Jacobian-transpose product of Eq. 10.9.

        For a revolute joint j with world axis z_j through o_j, the column of point p's Jacobian is
        ``z_j x (x_p - o_j)`` when p lies beyond j, else 0, so the product is
        ``z_j . (sum_{p beyond j} x_p x f_p - o_j x sum_{p beyond j} f_p)``: two matrix products over the
        points, no autograd.

        Args:
            frames: ``(..., F, 3, 4)`` from :meth:`body_points_planar`.
            points: ``(3, ..., P)`` body points at those frames.
            forces: ``(3, ..., P)`` workspace vectors f_p.

        Returns:
            ``(..., m)``, equal to backpropagating ``forces`` through the body points.
        """
        beyond = self._beyond.to(dtype=points.dtype, device=points.device).T  # (P, m): p moves with joint j
        x0, x1, x2 = points
        f0, f1, f2 = forces
        f_suf = forces @ beyond  # (3, ..., m) sum of f_p beyond each joint
        m_suf = (
            torch.stack([x1 * f2 - x2 * f1, x2 * f0 - x0 * f2, x0 * f1 - x1 * f0]) @ beyond
        )  # sum x_p x f_p
        jf = self._joint_frames.to(points.device)  # (m,) frame of each joint
        axes = self.axes.to(dtype=points.dtype, device=points.device)[jf]  # (m, 3) in frame coordinates
        Tj = frames.index_select(-3, jf)  # (..., m, 3, 4)
        z = (Tj[..., :3] * axes.unsqueeze(-2)).sum(-1).movedim(-1, 0)  # (3, ..., m) world axes
        o = Tj[..., 3].movedim(-1, 0)  # (3, ..., m) world origins
        o0, o1, o2 = o
        s0, s1, s2 = f_suf
        torque = m_suf - torch.stack([o1 * s2 - o2 * s1, o2 * s0 - o0 * s2, o0 * s1 - o1 * s0])
        return (z * torque).sum(0)

    def points_vjp(self, frames: Tensor, points: Tensor, forces: Tensor) -> Tensor:
        """:meth:`points_vjp_planar` for points and forces of shape ``(..., P, 3)``."""
        return self.points_vjp_planar(frames, points.movedim(-1, 0), forces.movedim(-1, 0))

    def radii(self, like: Tensor) -> Tensor:
        """Sphere radii ``(P,)`` in the dtype and device of ``like``."""
        return self.point_radius.to(dtype=like.dtype, device=like.device)

    def limits(self, like: Tensor) -> tuple[Tensor, Tensor]:
        """Joint limits ``((m,), (m,))`` in the dtype and device of ``like``."""
        return self.lower.to(dtype=like.dtype, device=like.device), self.upper.to(
            dtype=like.dtype, device=like.device
        )
