"""Shared CHOMP test worlds: the block and slab boxes in front of the arm, two collision-free start/goal pairs
whose straight lines pass through the block, and a scene's distance field on the grid around the arm."""

from learch_torch.chomp import Box, Scene, SignedDistanceField, VoxelGrid

BLOCK = Box("block", (0.55, 0.0, 0.55), (0.3, 0.6, 0.3))
SLAB = Box("slab", (0.3, -0.5, 0.2), (0.5, 0.05, 0.8))
START = [[-0.46, 0.2, -0.71, 0.55, -2.22, -0.28, 0.44], [0.21, 0.58, -1.67, 0.86, -0.81, -0.87, -1.21]]
GOAL = [[1.1, 1.03, -0.43, 1.71, 0.19, -0.46, -1.42], [1.06, 0.93, 0.22, 1.84, -0.49, -0.3, 0.9]]


def distance_field(scene: Scene, resolution: int) -> SignedDistanceField:
    """The scene's signed distance field on the 2.4 m cube from (-1.2, -1.2, -0.9), ``resolution`` voxels a side."""
    return SignedDistanceField.from_scene(
        scene, VoxelGrid(lower=(-1.2, -1.2, -0.9), size=2.4, resolution=resolution)
    )
