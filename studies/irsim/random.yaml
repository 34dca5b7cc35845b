# random: circles and polygons placed by ir-sim's own `random` distribution
# (reproducible: `vopf irsim` seeds ir-sim, --seed, 0 by default).
world:
  width: 10
  height: 10
  step_time: 0.1
  sample_time: 0.5  # rendering (--gif) only: one frame every 5 steps
  collision_mode: stop

robot:
  - kinematics: {name: omni}
    shape: {name: circle, radius: 0.2}
    state: [0.5, 0.5, 0.785398]
    goal: [9.5, 9.5, 0]
    vel_max: [0.5, 0.5]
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
  - number: 12
    distribution: {name: random, range_low: [1.5, 1.5, -3.14], range_high: [8.5, 8.5, 3.14]}
    shape: {name: circle, radius: 0.3, random_shape: true, radius_range: [0.15, 0.5]}
  - number: 6
    distribution: {name: random, range_low: [1.5, 1.5, -3.14], range_high: [8.5, 8.5, 3.14]}
    shape: {name: polygon, random_shape: true, avg_radius_range: [0.3, 0.6], irregularity_range: [0, 0.4], spikeyness_range: [0, 0.3], num_vertices_range: [4, 7]}
