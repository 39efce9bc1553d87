# Prevention measures for the workspace-sharing cell, as an engineer would write them.
# Check with: riskrl verify examples/workspace-sharing/cell.yaml --measures examples/workspace-sharing/measures.yaml
riskrl: 1
measures:
  # Speed limit where the arm picks from the conveyor and swings past the aisle: a
  # passer-by can reach in there (free impacts at the chest and back, hands clamped
  # against the conveyor).
  - tcp_zone: { min: [-1.0, 0.0, 0.8], max: [0.7, 1.0, 2.0] }
  # Speed limit over the work table, where the gripper descends onto the table top
  # within reach of the operator's hands.
  - tcp_zone: { min: [0.35, -0.35, 0.6], max: [1.05, 0.45, 1.4] }
