# riskrl example: direct collaboration (written for this project, after the paper's
# flexible workstation). Operator and robot work at one shared table: the arm is
# mounted near one edge, the operator stands at the opposite edge, and the arm picks
# a part from a tray on the table and sets it down on the table in front of the
# operator, who works on it there. A third party passes in an aisle further away.
#
# Units: metres, seconds, kilograms, radians. World frame: z up, floor at z = 0.
# Relative paths are relative to this file. Unknown keys are an error.
#
# Layout (floor x, y; the robot faces +x, towards the operator):
#   shared_table     x -0.3 .. 1.0,  y -0.6 .. 0.6,   top 0.75  robot base at (-0.15, 0)
#   control_cabinet  x -1.0 .. -0.6, y 0.7 .. 1.1,    top 1.2   robot controller on the floor
#   operator_side    x 1.05 .. 1.55, y -0.6 .. 0.6    operator, across the table from the robot
#   aisle            x -1.5 .. 1.5,  y -1.45 .. -1.0  third party, along the -y side
#   pick (tray)      (0.25, 0.35) on the table;  place  (0.60, -0.15), in the operator's reach

riskrl: 1                       # schema version of this file
name: direct-collaboration

# Floor grid on which access, reach and risk are computed.
grid:
  origin: [-1.6, -1.6]          # x, y of the lower-left corner
  size: [3.2, 3.2]              # extent in x, y -> 64 x 64 cells
  cell: 0.05                    # cell edge

robot:
  urdf: ../robots/arm6/arm6.urdf          # primitive UR5e-class arm with a gripper envelope
  base: { xyz: [-0.15, 0.0, 0.75], rpy: [0.0, 0.0, 0.0] }   # on the shared table top, 0.15 m from its edge
  tcp: { link: tool0, xyz: [0.0, 0.0, 0.12] }               # fingertip centre, 0.12 m out of the flange
  geometry: collision           # which URDF geometry is the robot surface
  allow_out_of_limits: false    # a joint value outside the URDF limits is an error
  surface_points: 1500          # points sampled on the robot surface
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

# The robot program, one cycle of 6.0 s, read from a CSV file: a header
# `time,<joint>,...` with the joints named below, then one row per waypoint
# (seconds, radians). The last row equals the first, so the program is a cycle.
# Waypoints (TCP in world x, y, z):
#   0.00  above the tray            (0.25,  0.35, 0.98)
#   0.60  pick from the tray        (0.25,  0.35, 0.78), 3 cm above the table top
#   1.20  lift                      (0.25,  0.35, 1.00)
#   2.25  above the work spot       (0.60, -0.15, 0.98), in the operator's reach
#   2.85  set the part down         (0.60, -0.15, 0.78), 3 cm above the table top
#   3.60  retract                   (0.50, -0.15, 1.05)
#   6.00  back above the tray (= first row) while the operator works on the part
# Waypoint times are multiples of 6.0 / 40 = 0.15 s, so every waypoint is a frame.
trajectory:
  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  csv: trajectory.csv
  interpolation: cubic          # linear | cubic, in joint space
  frames: 40                    # frames per cycle, uniform in time

# Static workstation components: obstacles to walking, fixed surfaces a body part
# can be clamped against. box: min/max corners; polygon: floor outline + height.
components:
  - { name: shared_table, box: { min: [-0.3, -0.6, 0.0], max: [1.0, 0.6, 0.75] } }
  - { name: control_cabinet, box: { min: [-1.0, 0.7, 0.0], max: [-0.6, 1.1, 1.2] } }

# Who can be in the cell and how they get there.
humans:
  clearance: 0.25               # m of free floor radius a person needs (gaps < 0.5 m are closed)
  access: border                # people enter from every edge of the grid
  types:
    operator:    { stature: 1.75, aware: true }    # trained, knows the robot's program
    third_party: { stature: 1.75, aware: false }   # passer-by, not trained

# Reasonably foreseeable human areas: where each kind of person is expected.
# exposure: hourly | daily | weekly | yearly | rare. (Optional `during: [t0, t1]`
# restricts an area to part of the cycle.)
areas:
  - { name: operator_side, human: operator, polygon: [[1.05, -0.6], [1.55, -0.6], [1.55, 0.6], [1.05, 0.6]], exposure: hourly }
  - { name: aisle, human: third_party, polygon: [[-1.5, -1.45], [1.5, -1.45], [1.5, -1.0], [-1.5, -1.0]], exposure: daily }

# Floor that must stay reachable at every frame, whatever measures are proposed:
# where the operator stands to work on the part.
mandatory_access:
  - { name: work_position, polygon: [[1.1, -0.35], [1.45, -0.35], [1.45, 0.35], [1.1, 0.35]] }

# Risk scale (0..5) and what is acceptable.
risk:
  acceptable: 2                 # highest acceptable risk level
  matrix: default               # IEC 62061 / ISO/TR 14121-2 hybrid, see docs/risk-model.md §6
  body_model: iso-ts-15066      # ISO/TS 15066 body regions and limits

# What the proposer may use, and the devices' data.
measures:
  max_actions: 16               # actions per episode
  physical_barrier: { height: 1.4, max_points: 6, thickness: 0.05 }          # fence: m, polyline points, m
  detection_barrier: { response_time: 0.03, resolution: 0.03, switching_time: 0.0, max_points: 4, iso13855: "2010" }  # light curtain: s, m, s
  tcp_zone: { max_zones: 2, min_speed_ratio: 0.05 }                          # speed-monitoring boxes

# Reward weights of the decision process (the defaults, see the README).
reward: { alpha_po: 5.0, cost: 0.1, success_bonus: 1.0, invalid_penalty: 0.1 }
