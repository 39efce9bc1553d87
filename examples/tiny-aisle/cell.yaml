# riskrl example: tiny-aisle, the smallest training check (written for this project).
# The workspace-sharing arm picks from a conveyor behind it and swings over the +y side
# to a work table in front of it; a third party passes in an aisle along +y. No
# operator station. A wall separates the aisle, entered only at its -x end; one fence
# across the aisle, before the arm's reach, should make every risk acceptable: the quickest signal that PPO, hybrid actions included,
# learns. A coarse grid (0.1 m), 20 frames and 400 surface points keep it fast.

riskrl: 1                       # schema version of this file
name: tiny-aisle

# Floor grid on which access, reach and risk are computed.
grid:
  origin: [-1.2, -1.2]          # x, y of the lower-left corner
  size: [2.4, 3.0]              # extent in x, y -> 24 x 30 cells
  cell: 0.1                     # cell edge

robot:
  urdf: ../robots/arm6/arm6.urdf          # primitive UR5e-class arm with a gripper envelope
  base: { xyz: [0.0, 0.0, 0.8], rpy: [0.0, 0.0, 0.0] }   # on top of robot_table (0.8 m)
  tcp: { link: tool0, xyz: [0.0, 0.0, 0.12] }            # fingertip centre, 0.12 m out of the flange
  geometry: collision           # which URDF geometry is the robot surface
  allow_out_of_limits: false    # a joint value outside the URDF limits is an error
  surface_points: 400           # points sampled on the robot surface
  payload: 2.0                  # kg, gripper + part (the URDF gripper link has no mass)
  moving_mass: auto             # kg; auto = links moved by shoulder_pan_joint = 17.7 kg
  contact_area: 1.0e-4          # m², smallest contact area of the robot (1 cm²)
  # Stopping behaviour after a stop signal (ISO 10218-1 Annex B style data).
  # CAVEAT: these are the UR5/CB3 Stop Category 0 chart values, used as a stand-in
  # for this UR5e-class arm. riskrl's model is a Category 1 stop, and the e-Series
  # publishes its own charts (Cat 0/1/2 at 33/66/100 % payload): replace these with
  # the chart values of your robot, speed, extension and payload before relying on them.
  stopping:
    reaction_time: 0.05         # s, detection + controller before braking starts.
                                # Assumption (riskrl default), not from the UR chart.
    joints:
      # Source for all three: Universal Robots UR5/CB3 user manual, stopping distance
      # and time, Stop Category 0, 100 % extension, 100 % speed (joint speed
      # 183 °/s = 3.194 rad/s), max payload 5 kg,
      # https://www.easymanua.ls/universal-robots/ur5/manual/23651?p=65
      # (page 65 of that manual).
      shoulder_pan_joint:  { time: 0.244, angle: 0.31, at_speed: 3.194 }   # J0 base: 0.31 rad / 244 ms
      shoulder_lift_joint: { time: 0.530, angle: 0.70, at_speed: 3.194 }   # J1 shoulder: 0.70 rad / 530 ms
      elbow_joint:         { time: 0.164, angle: 0.22, at_speed: 3.194 }   # J2 elbow: 0.22 rad / 164 ms
      # wrist joints are not charted: riskrl brakes them in the slowest charted time.

# The robot program: joint-space waypoints, one cycle of 7.2 s.
# Each row is [time, then one value per joint in the order of `joints`].
# The last row equals the first, so the program is a cycle (frames wrap round).
# Waypoint times are multiples of 7.2 / 40 = 0.18 s, so every waypoint is a frame.
trajectory:
  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  waypoints:
    #  t     pan      lift     elbow    wrist1   wrist2   wrist3      TCP in world (x, y, z)
    - [0.00, 2.7539, -0.9850, 0.8495, -1.4353, -1.5708, 0.0000]   # above the pick  (-0.72, 0.15, 1.15)
    - [0.72, 2.7539, -0.9283, 1.2746, -1.9172, -1.5708, 0.0000]   # pick on conveyor (-0.72, 0.15, 0.95), 5 cm above the belt
    - [1.44, 2.7539, -0.9488, 0.6601, -1.2820, -1.5708, 0.0000]   # lift             (-0.72, 0.15, 1.20)
    - [2.70, 1.3921, -0.9376, 0.7723, -1.4056, -1.5708, 0.7854]   # swing over the aisle side (0.00, 0.75, 1.15)
    - [3.60, -0.0515, -1.1479, 1.4870, -1.9099, -1.5708, 1.5708]  # above the place  (0.65, 0.10, 1.00), past the station
    - [4.14, -0.0515, -0.8640, 1.6814, -2.3883, -1.5708, 1.5708]  # place on work table (0.65, 0.10, 0.78), 3 cm above the top
    - [4.68, -0.0515, -1.1479, 1.4870, -1.9099, -1.5708, 1.5708]  # retract          (0.65, 0.10, 1.00)
    - [7.20, 2.7539, -0.9850, 0.8495, -1.4353, -1.5708, 0.0000]   # back over the aisle side to the start (= first row)
  interpolation: linear         # linear | cubic, in joint space
  frames: 20                    # frames per cycle, uniform in time

# Static workstation components: obstacles to walking, fixed surfaces a body part
# can be clamped against. box: min/max corners; polygon: floor outline + height.
components:
  - { name: robot_table, box: { min: [-0.3, -0.3, 0.0], max: [0.3, 0.3, 0.8] } }
  - { name: conveyor, polygon: [[-1.0, -1.15], [-0.6, -1.15], [-0.6, 0.6], [-1.0, 0.6]], height: 0.9 }
  - { name: aisle_wall, box: { min: [-1.2, 0.95, 0.0], max: [1.2, 1.05, 1.2] } }
  - { name: work_table, box: { min: [0.45, -0.4, 0.0], max: [1.05, 0.4, 0.75] } }

# Who can be in the cell and how they get there.
humans:
  clearance: 0.25               # m of free floor radius a person needs (gaps < 0.5 m are closed)
  access: [[[-1.2, 1.1], [-1.2, 1.75]]]   # people enter only at the aisle's -x end
  types:
    third_party: { stature: 1.75, aware: false }   # passer-by, not trained

# Where people are expected: only the passer-by in the aisle.
areas:
  - { name: aisle, human: third_party, polygon: [[-1.2, 1.05], [1.2, 1.05], [1.2, 1.8], [-1.2, 1.8]], exposure: weekly }

# Risk scale (0..5) and what is acceptable.
risk:
  acceptable: 2                 # highest acceptable risk level
  matrix: default               # IEC 62061 / ISO/TR 14121-2 hybrid, see docs/risk-model.md §6
  body_model: iso-ts-15066      # ISO/TS 15066 body regions and limits

# What the proposer may use, and the devices' data.
measures:
  max_actions: 4                # actions per episode
  physical_barrier: { height: 2.0, max_points: 6, thickness: 0.05 }          # fence: m, polyline points, m
  detection_barrier: { response_time: 0.03, resolution: 0.03, switching_time: 0.0, max_points: 4, iso13855: "2010" }  # light curtain: s, m, s
  tcp_zone: { max_zones: 2, min_speed_ratio: 0.05 }                          # speed-monitoring boxes

# Reward weights of the decision process (the defaults, see the README).
reward: { alpha_po: 5.0, cost: 0.1, success_bonus: 1.0, invalid_penalty: 0.1 }
