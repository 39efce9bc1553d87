# Prevention measures for the direct-collaboration cell, as an engineer would write
# them. Check with: riskrl verify examples/direct-collaboration/cell.yaml --measures examples/direct-collaboration/measures.yaml
riskrl: 1
measures:
  # Light curtain along the aisle's edge, 1 m from the shared table, monitoring all
  # cycle: far enough from the stopping robot (ISO 13855) to stop reach from the aisle.
  - detection_barrier: { points: [[-1.6, -1.0], [1.6, -1.0]], active: [0.0, 6.0] }
  # Speed limit over the shared table, where the operator's hands can be clamped
  # between the gripper and the table top (power and force limiting).
  - tcp_zone: { min: [0.0, -0.6, 0.7], max: [1.0, 0.6, 1.3] }
