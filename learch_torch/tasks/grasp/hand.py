"""The Barrett BH8-280 hand loaded with pytorch-kinematics, batched over preshapes (thesis 6.5.2).

The hand has four actuated values, ``(spread, f1, f2, f3)``: the spread of fingers 1 and 2 in unison and the
proximal angle of each finger, whose distal joint follows at one third (the ``<mimic>`` entries of
``data/urdf/bh280.urdf``, which pytorch-kinematics parses but does not apply: :class:`BarrettHand` reads them
and expands the actuated values into the eight joint values). Its collision geometry is spheres along the palm
face and each finger link, as the arm's body (:class:`learch_torch.chomp.body.BodySegment`).

Frames: ``T_hand_link`` in the hand's base frame (z out of the palm); shapes ``(..., 4)`` actuated values,
``(..., 8)`` joint values, ``(..., P, 3)`` body points, ``(..., 3, 3)`` fingertips (finger, xyz).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytorch_kinematics as pk
import torch
from torch import Tensor, nn

from learch_torch.chomp.body import BodySegment, sample_segments

__all__ = ["BARRETT_BODY", "ACTUATED", "BarrettHand", "default_hand_urdf_path"]

ACTUATED = ("spread", "f1", "f2", "f3")
FINGER_LINKS = (
    ("bh/f1_proximal", "bh/f1_distal"),
    ("bh/f2_proximal", "bh/f2_distal"),
    ("bh/f3_proximal", "bh/f3_distal"),
)
TIP_LINKS = ("bh/f1_tip", "bh/f2_tip", "bh/f3_tip")
PALM_LINK = "bh/palm"


def _palm_spheres() -> tuple[BodySegment, ...]:
    # 3 x 4 spheres of radius 12 mm just under the palm face (89 x 109.5 mm, FACTS "measured")
    out = []
    for x in (-0.0325, 0.0, 0.0325):
        out.append(BodySegment(PALM_LINK, (x, -0.0425, -0.012), (x, 0.0425, -0.012), 0.012, 4))
    return tuple(out)


# Link x axes run along the fingers (see the URDF header). Proximal: 0.070 long, about 25 mm wide; distal:
# 0.059 to the tip, its last sphere touching the tip point.
BARRETT_BODY: tuple[BodySegment, ...] = _palm_spheres() + tuple(
    seg
    for prox, dist in FINGER_LINKS
    for seg in (
        BodySegment(prox, (0.008, 0.0, 0.0), (0.062, 0.0, 0.0), 0.0125, 5),
        BodySegment(dist, (0.008, 0.0, 0.0), (0.0485, 0.0, 0.0), 0.0105, 4),
    )
)


def default_hand_urdf_path() -> Path:
    """``data/urdf/bh280.urdf`` of a source checkout, else the copy installed inside the package."""
    package = Path(__file__).resolve().parents[2]
    for candidate in (
        package.parent / "data" / "urdf" / "bh280.urdf",
        package / "data" / "urdf" / "bh280.urdf",
    ):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("the Barrett hand URDF (data/urdf/bh280.urdf) is missing from this installation")


def _coupling(urdf: bytes, joint_names: list[str], actuated_joints: list[str]) -> np.ndarray:
    """(8, 4) matrix A with q = A @ actuated, from the URDF's ``<mimic>`` multipliers (offsets must be 0)."""
    root = ET.fromstring(urdf)
    mimic: dict[str, tuple[str, float]] = {}
    for j in root.iter("joint"):
        m = j.find("mimic")
        if m is not None:
            if float(m.get("offset", 0.0)) != 0.0:
                raise ValueError(f"joint {j.get('name')!r}: mimic offsets are not supported")
            mimic[j.get("name")] = (m.get("joint"), float(m.get("multiplier", 1.0)))
    A = np.zeros((len(joint_names), len(actuated_joints)))
    for i, name in enumerate(joint_names):
        factor, src = 1.0, name
        while src in mimic:
            src, mult = mimic[src]
            factor *= mult
        if src not in actuated_joints:
            raise ValueError(f"joint {name!r} is neither actuated nor a mimic of an actuated joint")
        A[i, actuated_joints.index(src)] = factor
    return A


class BarrettHand(nn.Module):
    """The BH8-280 as a pytorch-kinematics chain with a sphere body.

    Args:
        urdf_path: the URDF (default :func:`default_hand_urdf_path`).

    Attributes:
        joint_names: the chain's eight joints (pytorch-kinematics order).
        coupling: ``(8, 4)`` buffer, joint values = coupling @ actuated values.
        lower, upper: ``(4,)`` limits of the actuated values.
        point_group: ``(P,)`` long buffer: 0 palm, 1..3 the finger of each body point.
        point_radius: ``(P,)`` sphere radii.
    """

    def __init__(self, urdf_path: str | Path | None = None) -> None:
        super().__init__()
        path = default_hand_urdf_path() if urdf_path is None else Path(urdf_path)
        if not path.is_file():
            raise FileNotFoundError(f"hand URDF not found: {path}")
        text = path.read_bytes()
        self.urdf_path = str(path)
        self.chain = pk.build_chain_from_urdf(text)
        self.joint_names = list(self.chain.get_joint_parameter_names())
        actuated_joints = ["bh/j11", "bh/j12", "bh/j22", "bh/j32"]
        self.register_buffer("coupling", torch.tensor(_coupling(text, self.joint_names, actuated_joints)))
        lo, hi = self.chain.get_joint_limits()
        idx = [self.joint_names.index(n) for n in actuated_joints]
        self.register_buffer("lower", torch.tensor(np.asarray(lo, float)[idx]))
        self.register_buffer("upper", torch.tensor(np.asarray(hi, float)[idx]))
        links, local, radii = sample_segments(BARRETT_BODY)
        self.point_links = links
        self.link_names = sorted(set(links), key=links.index)
        group = [0 if n == PALM_LINK else 1 + [n in f for f in FINGER_LINKS].index(True) for n in links]
        self.register_buffer("point_link", torch.tensor([self.link_names.index(n) for n in links]))
        self.register_buffer("point_local", torch.tensor(local))  # (P, 3) in link coordinates
        self.register_buffer("point_radius", torch.tensor(radii))  # (P,)
        self.register_buffer("point_group", torch.tensor(group))  # (P,)
        palm = self.chain.forward_kinematics(torch.zeros(1, len(self.joint_names)))[PALM_LINK]
        self.palm_z = float(palm.get_matrix()[0, 2, 3])  # the palm face's height in the hand frame

    @property
    def num_points(self) -> int:
        return int(self.point_radius.shape[0])

    def expand(self, actuated: Tensor) -> Tensor:
        """Joint values ``(..., 8)`` of actuated values ``(..., 4)`` (distal = proximal / 3, F2 spread = F1's)."""
        if actuated.shape[-1:] != (4,):
            raise ValueError(f"actuated values need a last dimension of 4, got shape {tuple(actuated.shape)}")
        return actuated @ self.coupling.to(actuated).T

    def frames(self, actuated: Tensor, names: list[str] | tuple[str, ...]) -> Tensor:
        """``T_hand_link`` ``(..., L, 4, 4)`` of the named links, by pytorch-kinematics."""
        lead = actuated.shape[:-1]
        q = self.expand(actuated).reshape(-1, len(self.joint_names))
        chain = self.chain.to(dtype=q.dtype, device=q.device)
        fk = chain.forward_kinematics(q)
        out = torch.stack([fk[n].get_matrix() for n in names], dim=1)  # (N, L, 4, 4)
        return out.reshape(*lead, len(names), 4, 4)

    def points(self, actuated: Tensor) -> Tensor:
        """Body sphere centres ``(..., P, 3)`` in the hand frame."""
        T = self.frames(actuated, self.link_names)  # (..., L, 4, 4)
        Tp = T[..., self.point_link.to(actuated.device), :3, :]  # (..., P, 3, 4)
        local = self.point_local.to(actuated)
        return torch.einsum("...pij,pj->...pi", Tp[..., :3], local) + Tp[..., 3]

    def fingertips(self, actuated: Tensor) -> Tensor:
        """Fingertip points ``(..., 3, 3)`` (finger, xyz) in the hand frame."""
        return self.frames(actuated, TIP_LINKS)[..., :3, 3]

    def clamp(self, actuated: Tensor) -> Tensor:
        """Actuated values clipped to the joint limits."""
        return torch.minimum(torch.maximum(actuated, self.lower.to(actuated)), self.upper.to(actuated))
