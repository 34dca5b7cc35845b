# u_trap: written by studies/irsim/make_worlds.py; its twin in walls-scenes.json
world:
  width: 10
  height: 10
  step_time: 0.1
  sample_time: 0.5  # rendering (--gif) only: one frame every 5 steps
  collision_mode: stop

robot:
  - shape: {name: circle, radius: 0.2}
    kinematics: {name: omni}
    vel_max: [0.5, 0.5]
    state: [1.0, 5.0, 0.0]
    goal: [9.0, 5.0, 0]
    behavior: {name: vopf}
    sensors:
      - name: lidar2d
        range_min: 0
        range_max: 2.5
        angle_range: 6.265732
        number: 360
        alpha: 0.1
    plot: {show_trajectory: true, traj_width: 0.06, show_goal: true}

obstacle:
  - shape: {name: rectangle, length: 2.1, width: 0.1}
    state: [5.0, 3.5, 0.0]
  - shape: {name: rectangle, length: 3.1, width: 0.1}
    state: [6.0, 5.0, 1.570796]
  - shape: {name: rectangle, length: 2.1, width: 0.1}
    state: [5.0, 6.5, 3.141593]
