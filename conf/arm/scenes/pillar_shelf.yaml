# A user scene for scripts/plan_arm.py (scene=conf/arm/scenes/pillar_shelf.yaml): the generated
# pillar_shelf layout (learch_torch.chomp.families.layout('pillar_shelf', 0)) written out as boxes.
# Each box: name, center and size (full side lengths, m) or lower and upper corners, optional yaw (rad).
# World frame: the robot's base plate, z up, the robot facing +x. Meshes: meshes: [{path: x.stl, position: [...]}]
boxes:
  - {name: floor, center: [0.4000, 0.0000, -0.7750], size: [2.0000, 2.2000, 0.0500]}
  - {name: pedestal, center: [0.0000, 0.0000, -0.3850], size: [0.3000, 0.3000, 0.7300]}
  - {name: table top, center: [0.6750, -0.0250, -0.0200], size: [0.6500, 0.7500, 0.0400]}
  - {name: table leg 0, center: [0.3800, -0.3700, -0.3950], size: [0.0500, 0.0500, 0.7100]}
  - {name: table leg 1, center: [0.3800, 0.3200, -0.3950], size: [0.0500, 0.0500, 0.7100]}
  - {name: table leg 2, center: [0.9700, -0.3700, -0.3950], size: [0.0500, 0.0500, 0.7100]}
  - {name: table leg 3, center: [0.9700, 0.3200, -0.3950], size: [0.0500, 0.0500, 0.7100]}
  - {name: shelf back, center: [0.3972, 0.8275, 0.0650], size: [0.5780, 0.0300, 1.6300]}
  - {name: shelf side near, center: [0.0932, 0.6825, 0.0650], size: [0.0300, 0.3200, 1.6300]}
  - {name: shelf side far, center: [0.7012, 0.6825, 0.0650], size: [0.0300, 0.3200, 1.6300]}
  - {name: shelf board -0.20, center: [0.3972, 0.6825, -0.2000], size: [0.5780, 0.3200, 0.0300]}
  - {name: shelf board +0.15, center: [0.3972, 0.6825, 0.1500], size: [0.5780, 0.3200, 0.0300]}
  - {name: shelf board +0.50, center: [0.3972, 0.6825, 0.5000], size: [0.5780, 0.3200, 0.0300]}
  - {name: shelf board +0.85, center: [0.3972, 0.6825, 0.8500], size: [0.5780, 0.3200, 0.0300]}
  - {name: pillar, center: [0.3717, 0.4188, 0.2750], size: [0.0600, 0.0600, 2.0500]}
