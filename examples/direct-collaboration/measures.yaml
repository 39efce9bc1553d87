# Prevention measures for the direct-collaboration cell, as an engineer would write
# them. Check with: riskrl verify examples/direct-collaboration/cell.yaml --measures examples/direct-collaboration/measures.yaml
riskrl: 1
measures:
  # Light curtain along the aisle, 0.1 m inside its edge and 1.1 m from the shared
  # table, monitoring all cycle: far enough from the stopping robot (ISO 13855), at
  # every frame and between frames, to stop reach from the aisle.
  - detection_barrier: { points: [[-1.6, -1.1], [1.6, -1.1]], active: [0.0, 6.0] }
  # Speed limit over the shared table top (up to 1.0 m), where the operator's hands can
  # be clamped between the gripper and the table (power and force limiting: the clamping
  # speed must stay within the hand's biomechanical limit). The box reaches 0.1 m below
  # the table top: the safety controller credits the limit only where the TCP is at
  # least its position tolerance (40 mm) inside the box, and the gripper comes down to
  # within a few centimetres of the top.
  - tcp_zone: { min: [0.0, -0.6, 0.6], max: [1.0, 0.6, 1.0] }
