# cafe-ad parameters: every knob of the pipeline, with its default, lives here and only here.
# The code reads each section into a frozen dataclass that rejects unknown and missing keys.
# Profiles in profiles/ override parts of this file: `cafe-ad params --profile tiny|paper`.
# Change one knob for one experiment with `dvc exp run -S section.key=value`.

data:
  # A real nuPlan data root (the folder holding nuplan-v1.1/ and maps/), or null to use the
  # synthetic world that the synth stage writes. NUPLAN_DATA_ROOT, NUPLAN_MAPS_ROOT and
  # NUPLAN_DB_FILES are honoured too (see cafe_ad/nuplan/roots.py for the precedence).
  nuplan_root: null
  synthetic_root: data/nuplan     # written by the synth stage
  maps_version: nuplan-maps-v1.0  # the map root's json file name, without .json
  db_glob: nuplan-v1.1/splits/*/*.db

scenario:
  # The devkit's scenario window (nuplan_scenario_mapping.yaml gives every type [15.0, -3.0]).
  duration_s: 15.0        # window length
  offset_s: -3.0          # window start relative to the tagged frame
  subsample_ratio: 0.5    # 20 Hz lidar_pc rows -> 10 Hz

# --- executor: how the stages that fan out (extract, cache, mine, evaluate) run their tasks ---
executor:
  # local: this process (a stage's workers <= 1) or a pool of its `workers` forked processes, as
  # always. ray: one Ray task per log / shard job / scenario on a Ray cluster, or on a local Ray
  # started for the stage (cafe_ad/execution/; needs the ray package, in the dev extra).
  kind: local
  address: null             # Ray cluster address; null = RAY_ADDRESS if set, else start a local Ray
  max_retries: 2            # extra attempts of a task that raised or whose worker died
  max_failure_share: 0.05   # failed tasks (after retries) the stage tolerates, as a share of its tasks;
                            # below it they go to <stage output folder>/task_failures.json, above it the stage fails
  num_cpus: null            # CPUs of a local Ray (null = all); ignored when joining a cluster

# --- synth: the synthetic nuPlan-format world (cafe_ad/synth) ---
synth:
  # The synthetic world (cafe_ad/synth): logs of an expert ego driving through traffic in the four
  # towns. Default profile: 10 logs x 225 s = 37.5 min of driving. The devkit drops the first 2 and
  # last 2 scenes of each log, so longer logs waste less: 225 s = 11 scenes, 7 of them valid.
  seed: 20240601          # root seed: per-log seeds and the towns derive from it
  logs: 10                # number of log DBs (10: 4 test logs, enough for the type-covering split to put
                          # every challenge type the root holds into test; 8 left one out)
  log_duration_s: 225.0   # driving per log (s)
  scene_duration_s: 20.0  # nuPlan scenes are at most ~20 s (docs/nuplan_schema.md)
  split: trainval         # nuplan-v1.1/splits/<split>/
  workers: 2              # processes generating logs in parallel (--workers overrides)
  naming:
    start_date: "2021.05.12"       # date of the first log; log k is start_date + k days
    vehicles: [12, 18, 26, 35, 39] # log vehicles 'veh-NN' (cycled)
    location_weights:              # share of logs per location (Las Vegas dominates nuPlan)
      us-nv-las-vegas-strip: 0.55
      us-pa-pittsburgh-hazelwood: 0.15
      us-ma-boston: 0.15
      sg-one-north: 0.15
    lidar_offset_us: 1350          # ego_pose.timestamp = lidar_pc.timestamp - offset (close, not equal)
  traffic:
    idm:                           # background drivers (Treiber's IDM; urban values)
      max_accel: 1.4               # m/s^2
      comfort_decel: 2.0           # m/s^2
      min_gap_m: 2.0               # standstill bumper gap
      time_headway_s: 1.4
      delta: 4.0
      max_decel: 6.0               # emergency braking bound
    vehicles:
      car_length_m: [4.3, 5.2]
      car_width_m: [1.8, 2.1]
      car_height_m: [1.4, 1.9]
      long_fraction: 0.04          # buses and trucks
      long_length_m: [9.0, 13.0]   # > 8 m: "long vehicle" (behind_long_vehicle, [C])
      long_width_m: 2.55
      long_height_m: 3.2
      scripted_long_speed_factor: 0.3   # the long_vehicle episode's bus/truck ahead crawls (a bus between stops): the
                                   # ego follows it 3-10 m behind (behind_long_vehicle [C]) only below ~5 m/s
      speed_factor: [0.8, 1.05]    # desired speed / speed limit, per vehicle
      turn_weights: [0.6, 0.2, 0.2, 0.02]  # STRAIGHT, LEFT, RIGHT, UTURN at each junction
      lane_change_rate_per_s: 0.01 # discretionary lane changes per vehicle-second
      lane_change_duration_s: 4.0  # the shortest; slower, it lasts long enough
      lane_change_max_heading_rad: 0.14  # never to cross steeper than this (8 deg), and
      lane_change_min_speed_mps: 3.0 # it starts only this fast (a car in a standing queue slid sideways into a parked
                                   # car, its recorded heading 40 deg off the lane)
      lane_change_gap_m: 4.0       # bumper gap needed in the target lane (plus speed terms)
      parked_curb_offset_m: 3.0    # parked car centre from the outer lane's centerline
    intersections:
      stop_speed_mps: 0.2          # "stopped" at a stop sign
      stop_window_m: 3.0           # ... within this of the stop line
      stop_wait_s: 1.0             # full stop before going
      request_distance_m: 5.0      # extra reach of a connector request beyond the IDM gap
      stop_margin_m: 0.5           # stop this far before lines / crosswalks
      conflict_distance_m: 2.5     # connectors closer than this conflict (one vehicle at a time)
      conflict_box_m: [5.2, 2.3]   # ... and so do connectors whose areas swept by a box this long x wide (the largest
                                   # car, the ego) overlap: a left and a right turn 3.5 m apart still touched corners
      conflict_long_box_m: [13.0, 2.55]  # ... or, for a longer vehicle (bus, truck), by this box against a car's
      yield_timeout_s: 6.0         # a turn waiting this long at the line reserves its connector: the
                                   # conflicting stream stops being granted (no endless permissive wait)
      box_exit_speed_mps: 2.0      # don't block the box: enter only with room (own length + gap) behind
                                   # every vehicle slower than this on the exit lane; only a queue's head asks
    pedestrians:
      size_m: [0.6, 0.6, 1.75]     # width, length, height
      speed_mps: [1.0, 1.6]
      walkway_per_100m: 2.0        # pedestrians per 100 m of curb (scaled by the episode)
      crossing_rate_per_s: 0.03    # new crossing pedestrians per crosswalk-second
      crossing_gap_s: 5.0          # start crossing when no vehicle arrives within this time
      curb_offset_m: 2.0           # walking line beyond the outer lane boundary
    cyclists:
      fraction: 0.04               # share of spawned road users on outer lanes
      size_m: [0.7, 1.8, 1.7]
      speed_mps: [3.5, 6.0]
      edge_offset_m: 0.9           # towards the curb from the lane centerline
    statics:
      zone_length_m: [15.0, 35.0]
      cone_spacing_m: 3.0
      cone_size_m: [0.4, 0.4, 0.7]
      barrier_size_m: [0.5, 2.0, 1.0]
      sign_size_m: [0.6, 0.3, 1.5]
      zone_lateral_m: 1.55         # cones stand at the curb edge of the lane (partly in it)
      generic_per_100m: 0.8        # bins, posts at the curb
      generic_size_m: [0.6, 0.6, 1.0]
      generic_curb_offset_m: 2.6
    vehicles_per_100m: 2.0         # moving vehicles per 100 m of lane
    parked_per_100m: 4.0           # parked cars per 100 m of outer lane
    spawn_radius_m: 80.0           # agents live (and are recorded) within this of the ego
    spawn_min_distance_m: 50.0     # new agents appear no closer than this (after the start)
    spawn_interval_s: 1.0
    despawn_radius_factor: 1.2     # agents beyond 1.2 x spawn_radius_m are removed (the margin keeps an agent at the
                                   # edge from being removed and spawned again)
    signal_clock_start_s: [0.0, 600.0]  # each drive's signal clock starts at a uniform time in this range (s)
    max_vehicles: 60
  expert:
    idm:                           # the ego: a little more cautious than the background
      max_accel: 1.2
      comfort_decel: 1.8
      min_gap_m: 2.5
      time_headway_s: 1.5
      delta: 4.0
      max_decel: 6.0
    speed_factor: [0.85, 1.05]     # desired speed / speed limit, drawn per episode
    accel_noise_std: 0.15          # m/s^2, correlated noise on the acceleration command
    accel_noise_tau_s: 2.0
    reaction_s: [0.4, 1.2]         # delay before pulling away from a stop
    track_settle_s: 0.4            # path tracking (synth/tracking.py): curvature feedforward, the offset error
    track_settle_min_m: 2.0        # closes critically damped over d = max(min, track_settle_s * v) of path
    max_lat_accel: 1.8             # m/s^2: slow for curves (turn connectors) to stay below this (comfortable urban
                                   # turning; nuPlan's comfort bound is 4.89, high_lateral_acceleration starts at 1.5);
                                   # at 2.5 the log replay's LQR tracker, starting a scenario mid-turn at steering 0,
                                   # lagged a right turn by 1.1 m and left the road (the lag grows as v^2 / R)
    curve_horizon_m: 40.0          # ... looking this far ahead on the route
    max_steer_rad: 0.6
    max_steer_rate: 0.8            # rad/s
    max_jerk: 3.0                  # m/s^3 on the acceleration command
    stop_finish_speed_mps: 1.5     # below this, braking for a standing obstacle (lead, line, pedestrian), the ego
                                   # brakes at the constant rate that stops it at its standstill gap, as drivers do:
                                   # the IDM's braking fades to 0 as the gap closes (it crept the last metre at
                                   # < 0.35 m/s^2, so no frame had stopping_with_lead's a < -0.6 at v < 0.3 [C])
    lane_change_duration_s: 4.0    # the shortest lane change; at lower speed it takes longer, so that the quintic
    lane_change_max_heading_rad: 0.14  # path crosses the lane at most this steeply (8 deg: 4 s takes 11.7 m/s, 4.7 s at
                                   # 10 m/s); 4 s at 6 m/s crossed at 15 deg and the replayed ego's straight TTC
                                   # projection hit the oncoming queue
    lane_change_rate_per_s: 0.04   # discretionary lane changes (gap accepted as the background's) per second on a
                                   # lane with a neighbour: about one per 25 s on multi-lane roads (arterials)
    lane_change_cooldown_s: 12.0   # ... at least this long apart
    lane_change_min_speed_mps: 3.0 # ... only while moving (no lane changes out of a standing queue)
    lane_change_min_lane_s_m: 10.0 # ... and this far into the lane: right at its start the ego's route projection read the
                                   # lane it came from, not the target (3.4 m of offset error, a weave off the road)
    turn_weights: [0.4, 0.29, 0.29, 0.02]  # the ego's route choice at junctions: STRAIGHT, LEFT, RIGHT, UTURN
                                   # (3 junctions in 5 turn where all are offered, as a drive to an address through
                                   # a grid does; most of a drive is still between junctions)
    pudo_dwell_s: [12.0, 30.0]     # time standing at a pick-up / drop-off stop
    pudo_search_m: 400.0           # pickup_dropoff: drive to the nearest PUDO zone within this route length
    pudo_retry_s: 2.0              # ... searching again this often (route prefers arterials) while none is in reach
    pudo_min_ahead_m: 25.0         # ... and stop in it no closer than this (room to brake)
    waiting_dwell_s: [20.0, 40.0]  # waiting: deliberate long stand at the curb (stationary)
    cruise_arterial_bonus: 8.0     # cruise: arterial lanes are this much more likely at each junction
    pudo_offset_m: 0.6             # shift towards the curb when pulling over
    route_horizon_m: 250.0
    start_lane_min_length_m: 60.0  # a drive starts on a lane at least this long (room to get going)
    script_ahead_m: [35.0, 90.0]   # episodes' scripted agents / stops (long vehicle, cones, waiting stop) this far ahead
    script_lane_margins_m: [10.0, 12.0]  # ... at least this far after their lane's start / before its end
    pullover_start_m: 40.0         # pick-up / waiting stop: pull over to the curb from this far before it
    pullover_s: 4.0                # ... over this long (and back out as long)
    stop_reached_m: 8.0            # ... the dwell begins once standing within this of the stop point
  episodes:                        # the mix; weight = relative frequency, duration_s = (lo, hi); min_per_log: each
                                   # log holds at least that many (a random non-first episode is replaced), so the
                                   # rare situations (behind_long_vehicle, waiting_for_pedestrian_to_cross,
                                   # changing_lane) reach every log and the type-covering split can put them in test
    cruise:               {weight: 3.0, duration_s: [20.0, 40.0], traffic_factor: 0.6, parked_factor: 0.5, pedestrian_factor: 0.5, traffic_speed_factor: 1.0, min_per_log: 0}
    urban:                {weight: 3.0, duration_s: [20.0, 40.0], traffic_factor: 1.0, parked_factor: 1.0, pedestrian_factor: 1.0, traffic_speed_factor: 1.0, min_per_log: 0}
    congestion:           {weight: 2.0, duration_s: [20.0, 40.0], traffic_factor: 4.0, parked_factor: 2.0, pedestrian_factor: 1.0, traffic_speed_factor: 0.6, min_per_log: 0}
    red_light_queue:      {weight: 2.5, duration_s: [20.0, 40.0], traffic_factor: 2.0, parked_factor: 1.0, pedestrian_factor: 1.0, traffic_speed_factor: 0.9, min_per_log: 0}
    pickup_dropoff:       {weight: 1.5, duration_s: [30.0, 50.0], traffic_factor: 1.0, parked_factor: 1.0, pedestrian_factor: 1.5, traffic_speed_factor: 1.0, min_per_log: 0}
    crossing_pedestrians: {weight: 0.6, duration_s: [15.0, 25.0], traffic_factor: 1.0, parked_factor: 1.0, pedestrian_factor: 2.0, traffic_speed_factor: 1.0, min_per_log: 1}
    long_vehicle:         {weight: 0.6, duration_s: [15.0, 30.0], traffic_factor: 0.8, parked_factor: 1.0, pedestrian_factor: 1.0, traffic_speed_factor: 1.0, min_per_log: 1}
    construction:         {weight: 0.5, duration_s: [15.0, 30.0], traffic_factor: 1.0, parked_factor: 0.5, pedestrian_factor: 0.5, traffic_speed_factor: 1.0, min_per_log: 0}
    lane_change:          {weight: 0.2, duration_s: [10.0, 20.0], traffic_factor: 0.8, parked_factor: 1.0, pedestrian_factor: 1.0, traffic_speed_factor: 1.0, min_per_log: 1}
    waiting:              {weight: 1.5, duration_s: [30.0, 60.0], traffic_factor: 0.7, parked_factor: 1.5, pedestrian_factor: 1.0, traffic_speed_factor: 1.0, min_per_log: 0}
  # Scenario taggers (cafe_ad/synth/taggers): thresholds per type and the labelling frequency.
  # [C] = nuplan-devkit docs/competition.md (official); INF = the project's own choice (nuPlan
  # publishes no value). Speeds m/s, accel m/s^2, jerk m/s^3, yaw rate rad/s, distances m, times s.
  tags:
    motion:
      stationary_speed: 0.3     # INF: "stopped" is not quantified; 0.3 = low_magnitude_speed's lower bound [C]
      low_speed_min: 0.3        # [C] low_magnitude_speed 0.3 < v < 1.2
      low_speed_max: 1.2        # [C]
      high_speed_min: 9.0       # [C] high_magnitude_speed v > 9 (medium = the band between, INF)
      low_accel: 1.0            # INF: "low acceleration" of the speed types, |a_lon| < 1.0
      high_jerk: 4.0            # INF: high_magnitude_jerk |jerk| > 4.0 (cf. comfort limit 4.13, not a tag value)
      lat_accel_min: 1.5        # [C] high_lateral_acceleration 1.5 < |a_lat| < 3
      lat_accel_max: 3.0        # [C]
      high_yaw_rate: 0.15       # INF: "high yaw rate" not quantified
      stop_decel: -0.6          # [C] stopping_with_lead a_lon < -0.6 (used by every stopping_* type, INF)
      stop_speed: 0.3           # [C] stopping_with_lead v < 0.3 (used by every stopping_* type, INF)
      pull_away_accel: 0.6      # INF: accelerating_at_* a_lon > 0.6 (mirror of stop_decel)
      pull_away_max_speed: 5.0  # INF: accelerating_at_* only below 5 m/s (pulling away from a stop)
    lead:
      lane_path_depth: 2        # INF: ego lane + 2 successor hops is "the ego's lane path"
      lookahead: 40.0           # INF: farthest lead looked for
      corridor_half_width: 1.5  # INF: |lateral| bound for bikes/pedestrians ahead (they carry no lane)
      stop_gap: 6.0             # [C] stopping_with_lead lead distance < 6 (bumper-to-box gap, INF)
      follow_ego_speed: 3.5     # [C] following_lane_with_lead ego v > 3.5
      follow_lead_speed: 3.5    # [C] lead v > 3.5
      follow_gap: 7.5           # [C] longitudinal distance < 7.5
      slow_lead_gap: 15.0       # INF: following_lane_with_slow_lead gap < 15
      slow_lead_speed: 3.5      # INF: slow lead = moving but below the [C] following lead speed
      without_lead_gap: 30.0    # INF: *_without_lead = no lead within 30
      queue_gap: 10.0           # INF: *_at_traffic_light/stop_sign_with_lead lead gap < 10
      long_gap_min: 3.0         # [C] behind_long_vehicle 3 < longitudinal distance < 10
      long_gap_max: 10.0        # [C]
      long_length: 8.0          # [C] length > 8
      long_lateral: 0.5         # [C] lateral distance < 0.5
      bike_gap: 10.0            # INF: behind_bike gap < 10 (behind_long_vehicle's upper bound)
      pedestrian_gap: 10.0      # INF: behind_pedestrian_on_driveable gap < 10
    proximity:
      radius: 8.0               # [C] near_multiple_vehicles / stationary_in_traffic within 8 (to the ego box, INF)
      min_vehicles: 6           # [C] more than 6 vehicles
      moving_speed: 0.3         # INF: an agent moves above 0.3 (same as stationary_speed)
      near_multiple_ego_speed: 6.0  # [C] near_multiple_vehicles ego v > 6
      pedestrian_radius: 8.0    # INF: the [C] 8 m radius reused for pedestrians
      min_pedestrians: 3        # INF: near_multiple_pedestrians = more than 3
      bike_radius: 8.0          # INF
      min_bikes: 1              # INF: near_multiple_bikes = more than 1
      long_vehicle_radius: 8.0  # INF: near_long_vehicle
      high_speed_vehicle_radius: 15.0  # INF: near_high_speed_vehicle
      high_speed_vehicle_speed: 15.0   # INF: agent v > 15
      static_object_radius: 15.0       # INF: near_trafficcone/barrier/construction_zone_sign
      map_query_radius: 20.0    # INF: performance bound, larger than every radius above
      crossing_ahead: 15.0      # INF: crossed_by_vehicle/bike agent gap ahead < 15
      crossing_corridor: 2.0    # INF: |lateral| < 2
      crossing_min_angle: 0.785 # INF: heading differs from the ego's by > 45 deg (and < 135 deg)
      crossing_speed: 1.0       # INF: crossing agent v > 1
    map:
      turn_start_window: 3.0    # INF: starting_* fires within the first 3 m travelled on a connector
      high_speed_turn: 5.0      # INF: starting_high/low_speed_turn split at 5 m/s
      stop_line_near: 6.0       # INF: front bumper within 6 of the lane end that carries the stop line
      stop_line_queue: 30.0     # INF: queued behind a lead within 30 of the stop line
      crosswalk_probe: 5.0      # INF: *_at_crosswalk = crosswalk within 5 ahead of the front bumper
      narrow_lane_width: 3.0    # INF: traversing_narrow_lane = lane narrower than 3.0
      lane_change_min_overlap: 0.5     # INF m^2: ego box area inside the adjacent lane ("in two lanes" [S])
      lane_change_neighbor_window: 15.0  # INF: changing_lane_with_lead/trail |lon| window in the target lane
    pedestrian:
      radius: 8.0               # [C] waiting_for_pedestrian_to_cross distance < 8
      time_to_intersection: 1.5 # [C] "< 1.5" (the source writes m; read as seconds, INF)
      corridor_half_width: 1.5  # INF: half-width of the ego's path the pedestrian is about to enter
    emit:
      default_interval_s: 1.0   # INF: one tag per type per 1 s of continuous condition (nuPlan labels sparsely)
      interval_s:               # INF per-type labelling frequency (nuPlan imposes one per type, issue #163):
        # CAFE-AD's dominant types are labelled densely, long-lasting or incidental states sparsely,
        # so the histogram has nuPlan's head (stationary / speed / intersection / PUDO) and long tail
        stationary: 1.0
        stationary_in_traffic: 0.25
        stationary_at_traffic_light_without_lead: 0.5
        stationary_at_traffic_light_with_lead: 2.0
        stationary_at_crosswalk: 3.0
        high_magnitude_speed: 1.0
        medium_magnitude_speed: 2.0
        low_magnitude_speed: 15.0
        traversing_intersection: 1.0
        traversing_traffic_light_intersection: 0.5
        traversing_pickup_dropoff: 0.25
        on_pickup_dropoff: 1.0
        near_long_vehicle: 4.0
        behind_long_vehicle: 4.0
        following_lane_with_slow_lead: 15.0
        following_lane_without_lead: 20.0
        on_intersection: 8.0
        on_traffic_light_intersection: 4.0
        traversing_crosswalk: 3.0
        near_multiple_pedestrians: 3.0
        near_pedestrian_on_crosswalk: 3.0
        accelerating_at_traffic_light: 3.0
        accelerating_at_crosswalk: 3.0
      rising_edge_types:        # tagged once per run, at its first frame ("at the start of ..." [C])
        - starting_left_turn
        - starting_right_turn
        - starting_u_turn
        - starting_straight_traffic_light_intersection_traversal
        - starting_straight_stop_sign_intersection_traversal
        - starting_high_speed_turn
        - starting_low_speed_turn
        - starting_protected_cross_turn
        - starting_protected_noncross_turn
        - starting_unprotected_cross_turn
        - starting_unprotected_noncross_turn
        - changing_lane
        - changing_lane_to_left
        - changing_lane_to_right
        - changing_lane_with_lead
        - changing_lane_with_trail
        - stopping_with_lead
        - stopping_at_traffic_light_with_lead
        - stopping_at_traffic_light_without_lead
        - stopping_at_stop_sign_with_lead
        - stopping_at_stop_sign_without_lead
        - stopping_at_stop_sign_no_crosswalk
        - stopping_at_crosswalk
      chunk_frames: 2000        # frames per block of (T, N) agent arrays (memory, not behaviour)
  town:
    # Road grid (cafe_ad/synth/town): nodes_x * nodes_y junctions, the perimeter a ring road.
    nodes_x: 5                       # junctions along the grid's x axis
    nodes_y: 5                       # junctions along the grid's y axis
    block_length_m: [100.0, 180.0]   # spacing of adjacent junctions, drawn per grid gap (city blocks: Boston,
                                     # Pittsburgh ~100 m, Las Vegas ~200 m; shorter blocks, more junctions)
    max_rotation_deg: 20.0           # the grid is rotated by a uniform angle in [-max, max]
    lane_width_m: 3.5                # every lane and connector
    arterial_period: 2               # grid line i is an arterial when i % period == period // 2
    arterial_lanes: 2                # lanes per direction on arterials (lane changes happen here)
    local_lanes: 1                   # lanes per direction on local streets
    arterial_speed_limits_mps: [11.18, 13.41, 15.65]  # 25 / 30 / 35 mph, drawn per grid line
    local_speed_limits_mps: [8.94, 11.18]             # 20 / 25 mph, drawn per grid line
    turn_speed_limit_mps: 6.7        # cap on turning connectors (15 mph)
    sample_spacing_m: 1.0            # centerline / boundary point spacing
    corner_setback_m: 7.0            # crossing road edge -> lane end (room for the crosswalk)
    # Junction control: arterial x arterial crossings may always get lights; other junctions
    # with 3+ legs draw lights / all-way stop / none by these shares. Ring-road corners: none.
    arterial_crossings_signalised: true
    signal_share: 0.35
    stop_sign_share: 0.4
    protected_turn_share: 0.5        # signalised junctions with a protected (far-side) turn phase
    signal_cycle_s: [45.0, 75.0]     # fixed-time cycle length, drawn per junction (short urban cycles: red
                                     # waits of 60 s+ at every other junction kept the ego standing half a drive)
    protected_turn_green_s: 8.0      # green of a protected turn phase
    yellow_s: 3.0                    # yellow after every green
    all_red_s: 1.0                   # clearance after every yellow
    uturn_share: 0.15                # approaches of 4-leg junctions with a u-turn connector
    uturn_reach_m: 9.0               # how far a u-turn reaches forward before turning back
    stop_line_depth_m: 0.5           # stop polygon depth along the lane, at the lane end
    # Areas
    crosswalk_width_m: 4.0
    crosswalk_gap_m: 1.0             # stop line -> crosswalk
    crosswalk_share: 0.8             # legs of controlled junctions with a crosswalk
    midblock_crosswalk_share: 0.1    # road sections with a mid-block crosswalk
    walkway_width_m: 2.5             # sidewalks along both road edges
    curb_gap_m: 0.5                  # road edge -> sidewalk
    gutter_m: 0.5                    # drivable strip beyond the outer lane boundary, in road segments and
                                     # junctions (nuPlan's road surfaces reach the curb; without it a
                                     # replayed expert whose LQR tracker lags a turn by 0.6 m left the map)
    pudo_share: 0.8                  # arterial sections (per direction) with a pickup/drop-off zone
    pudo_length_m: 40.0              # along the curb lane
    carpark_share: 0.3               # blocks with a car park reached by a driveway
    carpark_size_m: [50.0, 35.0]     # (along the road, depth)
    driveway_length_m: 12.0          # road edge -> car park edge
    driveway_setback_m: 4.0          # junction size margin around a driveway mouth
    driveway_speed_limit_mps: 4.5

# --- extract: scenario metadata and long-tail statistics (cafe_ad/scenarios) ---
extract:
  workers: 0          # processes reading logs in parallel; 0 = one per CPU core (--workers overrides)
  strict: false       # true: an unreadable log fails the stage instead of being reported and skipped
  static_types:       # types counted as "static" in reports/scenario_stats.json (ego not moving)
    - stationary
    - stationary_in_traffic
    - stationary_at_traffic_light_with_lead
    - stationary_at_traffic_light_without_lead
    - stationary_at_crosswalk
  descriptors:
    radius_m: 50.0                  # count vehicles/pedestrians/cyclists/static objects within this (centre to centre)
    lead_corridor_half_width_m: 1.75  # lead vehicle: centre within this lateral offset of the ego heading line (half a 3.5 m lane)
    lead_max_gap_m: 80.0            # no lead beyond this bumper-to-bumper gap
    light_lookahead_m: 60.0         # traffic light of the next connector on the expert path within this arc length
    intersection_horizon_m: 100.0   # distance to the next intersection is NaN beyond this
    future_horizon_s: 8.0           # "expert moves": displacement over the devkit's 8 s horizon...
    moving_threshold_m: 1.0         # ...greater than this

# --- split: train/val/test tokens, type ids, dominant-type mask (cafe_ad/scenarios) ---
split:
  seed: 0               # every random choice of the split (log assignment, sampling)
  train_size: 20000     # training scenarios drawn uniformly from the train logs (paper profile: 100000)
  token_list: null      # file of training tokens: one 16-hex per line (CAFE-AD's token_list.txt) or a devkit
                        # scenario_filter .yaml with scenario_tokens; overrides train_size/max_per_type
  max_per_type: null    # cap of training scenarios per type; null = no cap
  test_log_fraction: 0.2  # share of logs assigned whole to test (chosen first)
  val_log_fraction: 0.1   # share of logs assigned whole to val (from the rest); train/val/test are log-disjoint
  test_covers_types: true # test logs = a greedy cover of the scenario types (Test14 needs all 14 there); false = seeded random logs
  test_log_fraction_max: 0.4  # ... test may grow to this share of logs (default: 2 -> 4 of 10) while each extra log adds a missing type
  test_size: null       # cap of test scenarios (uniform sample of the test logs); null = all
  val_size: null        # cap of val scenarios; null = all
  filter:               # nuPlan ScenarioFilter semantics (cafe_ad/scenarios/filter.py); null = no restriction
    scenario_types: null  # keep only these types (a multi-tag token is labelled MAX of its allowed types)
    num_per_type: null    # at most this many scenarios per type (uniform, seeded)
    map_names: null       # keep only these maps (log.map_version)
    scenario_tokens: null # keep only these tokens
    log_names: null       # keep only these logs (db file names without .db)

# --- curate: training splits chosen by strategy (cafe_ad/curation; one dvc.yaml stage per strategy) ---
# Each strategy keeps the split stage's log assignment and its val/test rows as they are and
# draws its training rows from every candidate of the train logs (one row per token, labelled as
# the split labels it: MAX of the allowed tags; a multi-tag token counts once, under that label).
# Outputs per strategy under <out_dir>/<strategy>/: split.parquet (the split table's layout),
# candidates.parquet, manifest.json, token_list.txt, scenario_filter.yaml. reports/curation.md
# (report stage) compares them; curate.runs below trains planners on them and evaluates those.
curate:
  strategies: [uniform, type_cap, balanced, dedup]  # the dvc.yaml matrix reads this list. Not `hard` by default:
                          # its proxy costs ~11 CPU s per scored scenario on the synthetic world (tiny and paper run it)
  size: null              # training scenarios per strategy; null = split.train_size (type_cap/dedup may leave fewer)
  seed: 0                 # every random choice of the strategies (one sub-stream each)
  type_cap: 200           # type_cap: at most this many per type (the devkit's num_scenarios_per_type)
  balanced_alpha: 0.5     # balanced: a type's share ~ count ** (1 - alpha); 0 = uniform, 1 = equal per type
  dedup:                  # dedup: a later scenario of one log nearly repeating a kept one is dropped
    window_s: 10.0        # ... at most this long after it (s) ...
    max_displacement_diff_m: 1.0  # ... the expert's 8-s displacement within 1 m ...
    max_speed_diff_mps: 0.5       # ... the ego speed within 0.5 m/s ...
    max_agent_count_diff: 2       # ... and the vehicle + pedestrian + cyclist count within 2 (same label)
  hard:                   # hard: over-sample what a proxy marks hard
    proxy_pool: 8         # training candidates scored by the proxy (seeded uniform sample; one simulation each)
    planner: pdm_closed   # the proxy: this planner's closed-loop score ...
    observation: nonreactive  # ... under CLS-NR (as the mine stage ranks Test14-hard's pool)
    hard_below: 0.5       # a scored scenario is hard when its score is below this
    weight: 4.0           # its sampling weight (the others, scored or not, weigh 1)
    workers: 2            # simulation processes of the proxy
  out_dir: data/curate    # <out_dir>/<strategy>/
  runs:                   # planners trained on a curated split and evaluated (train_curated / evaluate_curated matrices)
    strategies: [uniform, dedup]  # trained strategies (uniform is required: the report pairs each with it); the
                          #   study overlay trains them all (benchmarks/overlays/curation_study.yaml)
    variants: [pluto]     # trained with train's steps and seed on each strategy's split, its own dominant mask
    planners: [pluto]     # evaluated (a variant or its _hybrid), CLS-NR ...
    splits: [random]      # ... on Test14-random
    observations: [nonreactive]
    root: data/curated_runs  # <root>/<strategy>/train/<variant>/, reports/<variant>.json, eval/<planner>/

# --- cache: PLUTO-style features in Parquet shards (cafe_ad/features) ---
# A trained model.pt stores the section it was trained on; the closed-loop planners build their
# features from that copy (cafe_ad/model/export.py), so a changed section here leaves them as trained.
cache:
  radius_m: 120.0             # map, agent and static-object query radius around the ego (PLUTO)
  sample_rate_hz: 10          # feature frame rate; the 20 Hz logs are read every 2nd frame
  history_s: 2.0              # 20 past frames + the current one (index 20)
  future_s: 8.0               # 80 future frames (targets and the expert projection)
  max_agents: 48              # nearest non-ego agents kept (A = 1 + 48)
  points_per_side: 20         # 3 sides x 20 points per map polygon (21 resampled -> 20 + vectors)
  min_speed_for_yaw_rate_mps: 0.2  # yaw rate and steering are 0 below this speed (PLUTO)
  reference_line:
    num_points: 120           # L, points per reference line
    spacing_m: 1.0            # ~ PLUTO's every 4th map point
    max_length_m: 120.0       # DFS depth over route successors and trim length ahead of the ego
    max_lanes: 15             # most lanes on one DFS path
    start_radius_m: 3.0       # start lanes: on-route lanes within 3 m of the ego ...
    start_min_length_m: 2.0   # ... longer than 2 m ...
    start_max_heading_error_rad: 1.5707963  # ... with heading error < pi/2
    prefer_length_ratio: 0.8  # keep paths longer than 0.8 x the longest when there are any
    duplicate_distance_m: 0.5 # drop a path within 0.5 m of a kept one
    max_lines: 12             # cap on R (PLUTO keeps all; 12 bounds the padded batch)
    projection_interval_s: 1.0  # expert projection at t = 1..8 s
  causal:
    interaction_distance_m: 4.0  # closest future approach < 4 m gives an interaction label
    free_path_margin_m: 3.0   # free path: braking distance + 3 m .. leader - 3 m
    braking_decel_mps2: 4.0   # comfortable braking for the braking distance v^2/(2a)
    red_light_lookahead_m: 60.0  # red connectors on the ego path this far ahead count
  cost_map:
    enabled: false            # the SDF cost map (PLUTO's ESDF loss input); off: 1.4 MB/sample
    size_px: 600              # 600 x 600 pixels ...
    resolution_m: 0.2         # ... at 0.2 m/px (120 m square)
    parked_min_valid_frames: 50   # agents seen >= 50 frames ...
    parked_max_displacement_m: 1.0  # ... that move < 1 m are carved out as parked
  split_path: data/split/split.parquet  # the split stage's samples (token, log_name, split, ...)
  splits: [train, val, test]  # which split values to build
  out_dir: data/cache         # shards/, index.parquet, summary.json
  shard_size: 2048            # most samples per shard; a log spills into several beyond that
  row_group_size: 64          # samples per Parquet row group (the data loader's read unit)
  workers: 2                  # log-parallel processes (override with --workers)
  seed: 0                     # data-loader shuffle seed

# --- model: the PLUTO / CAFE-AD planner (cafe_ad/model); `small` sizes train in minutes on 2
# CPU cores. Paper sizes (profiles/paper.yaml): dim 128, 4 heads, 4 + 4 layers, 12 modes,
# 64 frequencies, agent levels 32/64/128, points 128/256 (and cache.max_agents 48). ---
model:
  dim: 64                       # token width D (paper 128)
  num_heads: 2                  # attention heads, encoder and decoder (paper 4)
  encoder_depth: 4              # encoder blocks; APT prunes after blocks 1 and 3 (paper 4)
  decoder_depth: 2              # planning-decoder layers (paper 4)
  num_modes: 12                 # longitudinal modes M per reference line: the paper's 12 over 120 m = 10 m bins (6 = 20 m
                                # bins put 70% of the default root's training targets in mode 0; 12: 66%, the rest
                                # spread over 10..110 m; reports/train/<variant>.json target_modes)
  reference_line_length_m: 120.0  # reference lines span 120 m; mode interval = this / M
  # history_frames (cache history frames + the current one: 21 -> 20 difference steps) and
  # future_steps (the cache's future frames: 80 = 8 s at 10 Hz) follow from the cache: section
  fourier_frequencies: 16       # learned frequencies per scalar in the Fourier embedding (paper 64)
  mlp_ratio: 4.0                # FFN hidden / dim in encoder and decoder (PLUTO 4)
  drop_path: 0.2                # stochastic depth of the last encoder block, linspace from 0 (PLUTO 0.2)
  decoder_dropout: 0.1          # dropout in the planning decoder (PLUTO 0.1)
  state_dropout: 0.75           # p of masking each of v, a, steer in the ego encoder in training (PLUTO 0.75)
  points_hidden: [32, 64]       # PointsEncoder first-MLP widths (paper 128, 256)
  trajectory_frame: ego         # what the planning heads regress in: ego (PLUTO: x, y, heading, velocity in the ego
                                # frame) or reference_line (arc length + lateral offset along each candidate's line,
                                # heading / velocity in its tangent frame; cafe_ad/model/line_frame.py)
  agent_encoder:                # plain-torch stand-in for PLUTO's NAT + FPN history encoder
    stem_dim: 16                # Conv1d stem channels (paper 32)
    level_dims: [16, 32, 64]    # channels per level, length 20 -> 10 -> 5 (paper 32, 64, 128)
    level_depths: [1, 1, 1]     # transformer blocks per level (paper 2, 2, 2)
    level_heads: [1, 2, 2]      # heads per level (paper 2, 4, 8)
    mlp_ratio: 3.0              # level-block MLP hidden / dim (PLUTO 3)
  apt:                          # APT-Encoder token pruning (CAFE-AD prune_block)
    prune_after_blocks: [1, 3]  # 0-based blocks pruned before their FFN (released [1, 3])
    keep_ratio: 0.9             # pi_p: kept fraction of each padded token group (released 0.9)
    attention_keep_ratio: 0.9   # per-query kept keys per group; == keep_ratio is a no-op (released 0.9)
    prune_at_inference: false   # the release never prunes at inference
  relevance_schedule:           # CSFI quantile pi_o: 0.9 -> 0.5 by 0.1 every 100 steps, then reset
    start_tenths: 9             # 0.9, in tenths so the cycle is exactly 500 steps
    floor_tenths: 5             # 0.5
    step_tenths: 1              # 0.1
    steps_per_value: 100        # optimiser steps per value
  loss:                         # PLUTO objective
    contrast_temperature: 0.1   # InfoNCE temperature (PLUTO 0.1)
    collision_circle_margin_m: 0.2  # subtracted from each ego-circle radius (PLUTO 0.2 m)
    weights: {reg: 1.0, cls: 1.0, pred: 1.0, contrast: 1.0, collision: 1.0, ref_free: 1.0}  # all 1 in PLUTO
  csfi_seed: 0                  # seed of the CSFI partner and lambda draws
  share_encoder_prefix: true    # forward_pair: E and E' share tokens + encoder up to the first pruning point
                                # (one dropout/drop-path draw for both; the release draws per pass); false = 2 passes

# --- metrics: nuPlan closed-loop metrics and the CLS-NR / CLS-R score (cafe_ad/sim/metrics) ---
# Values from nuplan-devkit configs (script/config/common/simulation_metric/**, cited per key)
# and metric_aggregator/closed_loop_*_agents_weighted_average.yaml; see shared/reference/nuplan-closed-loop.md.
metrics:
  collisions:
    stopped_speed_mps: 0.05       # ego_at_fault_collisions: STOPPED_EGO / STOPPED_TRACK at <= 5e-2 m/s
    ahead_angle_deg: 30.0         # idm/utils.is_agent_ahead angle tolerance (TTC candidates)
    behind_angle_deg: 150.0       # idm/utils.is_agent_behind (ACTIVE_REAR, TTC exclusion)
    max_violations_vru: 0         # no_ego_at_fault_collisions.yaml max_violation_threshold_vru
    max_violations_vehicle: 0     # ... max_violation_threshold_vehicle
    max_violations_object: 1      # ... max_violation_threshold_object (1 object -> 0.5)
  ttc:
    time_step_s: 0.1              # time_to_collision_within_bound.yaml time_step_size
    time_horizon_s: 3.0           # ... time_horizon (steps np.arange(0.1, 3.0, 0.1))
    least_min_ttc_s: 0.95         # ... least_min_ttc
    stopped_speed_mps: 0.005      # compute_time_to_collision stopped_speed_threshold default 5e-3
  drivable_max_violation_m: 0.3   # drivable_area_compliance.yaml max_violation_threshold
  direction:
    compliance_threshold_m: 2.0   # driving_direction_compliance.yaml driving_direction_compliance_threshold
    violation_threshold_m: 6.0    # ... driving_direction_violation_threshold
    time_horizon_s: 1.0           # ... time_horizon
  score_progress_threshold_m: 2.0 # ego_progress_along_expert_route.yaml (the docs say 0.1; the config wins)
  min_progress_ratio: 0.2         # ego_is_making_progress.yaml min_progress_threshold
  max_overspeed_mps: 2.23         # speed_limit_compliance.yaml max_overspeed_value_threshold
  comfort:                        # ego_is_comfortable + ego_*_acceleration/jerk/yaw yaml bounds
    min_lon_accel: -4.05          # ego_lon_acceleration min_bound
    max_lon_accel: 2.40           # ego_lon_acceleration max_bound
    max_abs_lat_accel: 4.89       # ego_lat_acceleration max_bound
    max_abs_jerk: 8.37            # ego_jerk max_abs_bound
    max_abs_lon_jerk: 4.13        # ego_lon_jerk max_abs_bound
    max_abs_yaw_rate: 0.95        # ego_yaw_rate max_abs_bound
    max_abs_yaw_accel: 1.93       # ego_yaw_acceleration max_abs_bound
    accel_window: 8               # state_extractors.extract_ego_acceleration window_length
    accel_poly: 2                 # ... poly_order
    jerk_window: 15               # extract_ego_jerk window_length
    jerk_poly: 2                  # ... poly_order
    yaw_window: 5                 # approximate_derivatives default (extract_ego_yaw_rate never passes its 15)
    yaw_rate_poly: 2              # extract_ego_yaw_rate poly_order
    yaw_accel_poly: 3             # ego_yaw_acceleration: 2nd derivative, poly_order 3
    decimals: 8                   # state_extractors round to 8 decimals
  route_proximal_connector_m: 5.0 # route_extractor.get_route: keep the previous connector within 5 m
  expert_l2_heading_weight: 2.5   # ego_expert_l2_error_with_yaw heading_diff_weight (the devkit's test of the metric)
  open_loop:                      # nuPlan's open-loop score, OLS (simulation_metric/open_loop_boxes + its aggregator)
    comparison_horizons_s: [3, 5, 8]    # planner_expert_*_within_bound comparison_horizon
    comparison_frequency_hz: 1          # ... comparison_frequency (1 Hz: every 10th frame, poses 1 s apart)
    max_average_l2_error_m: 8.0         # planner_expert_average_l2_error_within_bound max_average_l2_error_threshold
    max_final_l2_error_m: 8.0           # planner_expert_final_l2_error_within_bound max_final_l2_error_threshold
    max_average_heading_error_rad: 0.8  # planner_expert_average_heading_error_within_bound threshold
    max_final_heading_error_rad: 0.8    # planner_expert_final_heading_error_within_bound threshold
    max_displacement_m: [6.0, 8.0, 16.0]  # planner_miss_rate_within_bound max_displacement_threshold per horizon
    max_miss_rate: 0.3                  # ... max_miss_rate_threshold
    multipliers: [planner_miss_rate_within_bound]  # open_loop_boxes_weighted_average multiple_metrics
    weights:                            # ... metric_weights (denominator 6)
      planner_expert_average_l2_error_within_bound: 1.0
      planner_expert_final_l2_error_within_bound: 1.0
      planner_expert_average_heading_error_within_bound: 2.0
      planner_expert_final_heading_error_within_bound: 2.0
  multipliers:                    # closed_loop_*_weighted_average.yaml multiple_metrics
    - no_ego_at_fault_collisions
    - drivable_area_compliance
    - driving_direction_compliance
    - ego_is_making_progress
  weights:                        # ... metric_weights (denominator 16)
    ego_progress_along_expert_route: 5.0
    time_to_collision_within_bound: 5.0
    speed_limit_compliance: 4.0
    ego_is_comfortable: 2.0

planners:                       # closed-loop planners (cafe_ad/sim/planners)
  idm:                          # devkit IdmPlanner, idm_planner.yaml
    target_velocity_mps: 10.0   # v0 without a lane speed limit (devkit 10)
    idm:
      min_gap_m: 1.0            # s0 (devkit 1.0)
      headway_s: 1.5            # T (devkit 1.5)
      accel_max_mps2: 1.0       # a (devkit 1.0)
      decel_max_mps2: 3.0       # b (devkit idm_planner.yaml 3.0)
      exponent: 4.0             # delta (devkit 4)
      clip_negative_speed: true # devkit keeps v >= 0
    num_samples: 16             # 16 poses after the current one (devkit)
    sample_interval_s: 0.5      # x 0.5 s = 8 s horizon (devkit)
    occupancy_radius_m: 40.0    # objects considered around the ego centre (devkit 40)
  pdm:                          # tuplan_garage PDM-Closed, pdm_closed_planner.yaml
    lookahead_roadblocks: 30    # Dijkstra goal: route roadblock 30 ahead, or the last (tuplan)
    lateral_offsets_m: [-1.0, 0.0, 1.0]  # centreline and +-1 m (tuplan)
    speed_fractions: [0.2, 0.4, 0.6, 0.8, 1.0]  # IDM targets x lane speed limit (tuplan) -> 15 proposals
    fallback_speed_limit_mps: 15.0  # lane without a limit (tuplan)
    idm:
      min_gap_m: 1.0            # s0 (tuplan 1.0)
      headway_s: 1.5            # T (tuplan 1.5)
      accel_max_mps2: 1.5       # a (tuplan 1.5)
      decel_max_mps2: 3.0       # b (tuplan 3.0)
      exponent: 10.0            # delta (tuplan 10)
      clip_negative_speed: false  # tuplan's batch IDM does not clip v
    dt_s: 0.1                   # proposal and simulation step (tuplan)
    proposal_horizon_s: 4.0     # 40 scored steps (tuplan)
    output_horizon_s: 8.0       # returned trajectory, re-unrolled IDM (tuplan)
    lead_refresh_steps: 2       # lead recomputed every 2nd step (tuplan)
    first_step_lead_at_origin: true  # tuplan's released quirk: step 1 sees a lead at gap s0 (closed-loop §8.7)
    forecast:                   # tuplan PDMObservation
      radius_m: 50.0            # objects within 50 m (tuplan)
      max_vehicles: 50          # nearest-first caps (tuplan 50 / 25 / 10 / 50)
      max_pedestrians: 25
      max_bicycles: 10
      max_static: 50
      map_interval_s: 0.2       # occupancy maps every 0.2 s (tuplan)
      horizon_s: 8.0            # 41 maps, 0..8 s (tuplan)
    scorer:                     # tuplan PDMScorer
      weight_progress: 5.0      # (tuplan 5)
      weight_ttc: 5.0           # (tuplan 5)
      weight_speed_limit: 0.0   # not used by PDM (tuplan)
      weight_comfort: 2.0       # (tuplan 2) -> weights sum 12
      static_collision_score: 0.5  # at-fault hit on a static object (tuplan 0.5)
      red_light_collision: false   # tuplan ignores red lights in collision / TTC
      stopped_speed_mps: 0.05   # devkit collision classification threshold
      ttc_stopped_speed_mps: 0.005  # tuplan STOPPED_SPEED_THRESHOLD 5e-3
      ttc_future_steps: [0, 3, 6, 9]  # +0, 0.3, 0.6, 0.9 s (tuplan)
      ahead_angle_rad: 0.5235987755982988   # 30 deg (devkit _is_agent_ahead)
      behind_angle_rad: 2.6179938779914944  # 150 deg (devkit _is_agent_behind)
      direction_compliance_m: 2.0   # (tuplan 2 m)
      direction_violation_m: 6.0    # (tuplan 6 m)
      direction_per_segment: true   # oncoming distance per contiguous segment (closed-loop §5)
      reverse_max_frames: -1        # PDM has no reverse rule
      progress_min_m: 0.1           # (tuplan 0.1 m)
      max_overspeed_mps: 2.23       # (nuPlan; unused with weight 0)
      uncomfortable_multiplier: 1.0     # PDM: none
      low_speed_score_multiplier: 1.0   # PDM: none
      low_speed_score_threshold: 0.0    # PDM: none
      comfort: &comfort_bounds      # nuPlan ego_is_comfortable, savgol window = full 41-sample horizon (tuplan)
        min_lon_accel_mps2: -4.05
        max_lon_accel_mps2: 2.40
        max_abs_lat_accel_mps2: 4.89
        max_abs_jerk_mps3: 8.37
        max_abs_lon_jerk_mps3: 4.13
        max_abs_yaw_rate_radps: 0.95
        max_abs_yaw_accel_radps2: 1.93
        accel_window: 41          # tuplan: the whole horizon (devkit 8)
        accel_poly_order: 2
        jerk_window: 41           # tuplan: the whole horizon (devkit 15)
        jerk_poly_order: 2
        yaw_rate_window: 41       # tuplan: the whole horizon (devkit 5)
        yaw_rate_poly_order: 2
        yaw_accel_window: 41      # tuplan: the whole horizon (devkit 5)
        yaw_accel_poly_order: 3
    emergency:                  # tuplan PDMEmergencyBrake
      time_to_collision_s: 2.0  # at-fault collision within 2 s (tuplan)
      max_ego_speed_mps: 5.0    # and ego speed <= 5 m/s (tuplan)
      min_accel_mps2: -4.05     # P-controller clip (tuplan)
      max_accel_mps2: 2.40
      gain_moving: 10.0         # k_p while v > 0.2 (tuplan)
      gain_stopped: 4.0         # k_p below (tuplan)
      gain_d: 1.0               # k_d below (tuplan)
      stop_speed_mps: 0.2       # (tuplan)
      velocity_lead: 1.1        # pose speed 11/10 (v + a) (tuplan)
  learned:
    checkpoint: null            # an exported model.pt (the evaluate stage sets it); its features follow the cache: section stored in it, not this file's
    device: cpu                 # the model's steps are 1 / cache.sample_rate_hz apart (0.1 s, PLUTO)
  hybrid:                       # PLUTO post-processing (CAFE-AD method §5)
    top_k: 20                   # learned candidates rescored (PLUTO 20)
    ref_free_score: 0.25        # learning score of the ref-free trajectory (PLUTO)
    learning_weight: 0.3        # final = rule + 0.3 x learning (PLUTO)
    horizon_s: 4.0              # 40 steps at 0.1 s (PLUTO TrajectoryEvaluator)
    scorer:                     # PLUTO TrajectoryEvaluator
      weight_progress: 5.0
      weight_ttc: 5.0
      weight_speed_limit: 2.0   # (PLUTO 2)
      weight_comfort: 2.0
      static_collision_score: 0.5
      red_light_collision: true # PLUTO: an overlap with a red light scores 0
      stopped_speed_mps: 0.05
      ttc_stopped_speed_mps: 0.005
      ttc_future_steps: [2, 4, 6, 8]  # PLUTO at dt 0.1
      ahead_angle_rad: 0.5235987755982988
      behind_angle_rad: 2.6179938779914944
      direction_compliance_m: 4.0   # (PLUTO 4 m)
      direction_violation_m: 12.0   # (PLUTO 12 m)
      direction_per_segment: false  # PLUTO sums the whole horizon
      reverse_max_frames: 5         # PLUTO: > 5 frames with v_x < 0 -> 0
      progress_min_m: 0.1
      max_overspeed_mps: 2.23
      uncomfortable_multiplier: 0.5   # PLUTO x0.5 if uncomfortable
      low_speed_score_multiplier: 0.5 # PLUTO x0.5 if the speed score < 0.5
      low_speed_score_threshold: 0.5
      comfort: *comfort_bounds
    emergency:                  # PLUTO EmergencyBrake
      max_ego_speed_mps: 8.0    # (PLUTO 8)
      min_accel_mps2: -2.40     # trigger time max(v / 2.4 + 0.5, 3) (PLUTO)
      margin_s: 0.5
      min_time_s: 3.0
      emergency_decel_mps2: -4.05  # soft brake possible if ttc > v / 4.05 + 0.5 (PLUTO)
      soft_min_accel_mps2: -4.0    # soft profile a >= -4 (PLUTO)
      hard_accel_mps2: -4.5        # hard profile (PLUTO)
      speed_gain: 0.9090909090909091  # zero-speed reference through the LQR: a = -(10/11) v (devkit)

# --- sim: the closed-loop simulator core (cafe_ad/sim; devkit nuplan/planning/simulation) ---
sim:
  history_buffer_duration_s: 2.0  # simulation_history_buffer_duration; the devkit adds one 0.1 s step -> 22 frames
  lqr:                            # two-stage controller, tracker (config/simulation/ego_controller/tracker/lqr_tracker.yaml)
    q_longitudinal: [10.0]        # velocity error weight
    r_longitudinal: [1.0]         # acceleration weight
    q_lateral: [1.0, 10.0, 0.0]   # lateral error, heading error, steering angle
    r_lateral: [1.0]              # steering-rate weight
    discretization_time_s: 0.1    # reference resampling / LQR step
    tracking_horizon: 10          # steps: v_ref is read 1.0 s ahead
    jerk_penalty: 1.0e-4          # velocity fit regulariser
    curvature_rate_penalty: 1.0e-2  # curvature fit regulariser
    initial_curvature_penalty: 1.0e-10  # tracker_utils.INITIAL_CURVATURE_PENALTY
    stopping_proportional_gain: 0.5  # a = -0.5 (v - v_ref) near standstill
    stopping_velocity_mps: 0.2    # P controller when v_ref and v are both <= this
  bicycle:                        # motion model (controller/motion_model/kinematic_bicycle.py defaults)
    max_steering_angle_rad: 1.0471975511965976  # pi / 3
    accel_time_constant_s: 0.2    # first-order lag on the acceleration command
    steering_angle_time_constant_s: 0.05  # first-order lag on the steering angle
  idm_agents:                     # CLS-R (config/simulation/observation/idm_agents_observation.yaml)
    target_velocity_mps: 10.0     # v0 when the lane has no speed limit
    min_gap_m: 1.0                # s0
    headway_time_s: 1.5           # T
    accel_max_mps2: 1.0           # a
    decel_max_mps2: 2.0           # b
    acceleration_exponent: 4.0    # delta (idm_policy.py)
    minimum_path_length_m: 20.0   # extend the route while path-to-go < 20 m + v0 T
    max_route_len: 5              # IDMAgent route deque length
    radius_m: 100.0               # agents beyond this from the ego centre are removed
    open_loop_types: [pedestrian, barrier, czone_sign, traffic_cone, generic_object]  # bicycles are in neither list: dropped
  log_replay:                     # expert planner (config/planner/log_future_planner.yaml)
    horizon_s: 8.0                # future_trajectory_sampling.time_horizon
    num_poses: 16                 # 0.5 s spacing

# --- mine: Test14-hard / Test14-random on any data (cafe_ad/sim/mining.py) ---
mine:
  pool_split: test            # mine the test split (PlanTF builds Test14 from nuplan-v1.1/test)
  types:                      # the 14 challenge types (nuplan_challenge_scenarios.yaml)
    - starting_left_turn
    - starting_right_turn
    - starting_straight_traffic_light_intersection_traversal
    - stopping_with_lead
    - high_lateral_acceleration
    - high_magnitude_speed
    - low_magnitude_speed
    - traversing_pickup_dropoff
    - waiting_for_pedestrian_to_cross
    - behind_long_vehicle
    - stationary_in_traffic
    - near_multiple_vehicles
    - changing_lane
    - following_lane_with_lead
  all_tags: true              # a token counts for every challenge type it is tagged with (nuPlan: one scenario per (token, tag))
  timestamp_threshold_s: 15.0 # scenarios of one type in one log >= 15 s apart (planTF test14 configs); null = off
  pool_per_type: 3            # N scenarios per type run with PDM-Closed (paper profile: PlanTF's 100) ...
  keep_per_type: 1            # ... the K worst kept (Test14-hard); Test14-random: K random per type (paper: 20).
  stationary_per_type: 2      # static-type scenarios whose expert moves off, per type (stationary-progress analysis); 0 = none
                              # Small default: 36 evaluate runs x K per type must fit the 20-min default repro
  planner: pdm_closed         # the mining planner
  observation: nonreactive    # CLS-NR scores rank the pool
  seed: 0                     # pool and random-split draws
  workers: 2                  # simulation processes (--workers overrides)

# --- evaluate: closed-loop evaluation per planner x observation x split (cafe_ad/stages/evaluate.py, cafe_ad/sim/evaluation.py) ---
evaluate:
  failed_scenarios: excluded  # a failed simulation (planner or simulation raised): left out of the aggregate (excluded: the devkit's, it writes no metrics) or scored 0 (zero); always a row with its error
  workers: 2                  # simulation processes (--workers overrides)
  stationary_observations: [nonreactive]  # the stationary set's runs (what analyze.stationary reads); Test14 splits: both
  planner_splits:             # planner -> the mined splits it runs on (not listed: all); each only what is read of it:
    apt: [hard]               # the ablation arms: Table II and the long-tail plot (Test14-hard)
    csfi: [hard]
    pluto_hybrid: [hard, random]  # the hybrids: Table I (Test14-hard and -random)
    cafe_hybrid: [hard, random]
  planner_observations:       # planner -> its observation models (not listed: all)
    apt: [nonreactive, reactive]  # Table II: CLS-R and CLS-NR
    csfi: [nonreactive, reactive]


# --- history: compact simulation histories the evaluate stage keeps (cafe_ad/sim/history_store.py) ---
# One compressed .npz per (planner, observation, scenario), what the browse stage replays.
history:
  out_dir: data/histories       # <out_dir>/<planner>/<observation>/<token>_<type>.npz
  trajectory_stride: 5          # keep every 5th pose of the planner's trajectory at each step (0.5 s)

# --- train: one planner variant per run (cafe_ad/training; `cafe-ad train --variant V`) ---
# `small` default: the synthetic default trains each of the 4 variants in about a minute and a
# half on 2 CPU cores (few batches per epoch). Paper values: profiles/paper.yaml. Try a change with e.g.
# `dvc exp run -S train.optim.epochs=6`.
train:
  optim:                        # AdamW + WarmupCos, per epoch (PLUTO / CAFE-AD trainer)
    lr: 0.001                   # peak learning rate, planner and classifier (release 1e-3)
    min_lr: 1.0e-06             # cosine floor (a literal in PLUTO's code)
    weight_decay: 0.0001        # on Linear/Conv/attention weights only (release 1e-4)
    warmup_epochs: 1            # linear LR warm-up; also the CSFI-free phase (paper 3)
    epochs: 6                   # total epochs (paper 25)
  batch_size: 4                 # anchors per device and step; x3 with the contrastive triplet (paper 32)
  seed: 0                       # global RNGs, epoch shuffle, augmentation draws
  shuffle_window_groups: 16     # cache row groups (cache.row_group_size samples of one log each) shuffled together: a batch
                                #   mixes 16 log snippets (1 = one snippet for tens of batches: the planner learned only the
                                #   mode prior); each loader worker holds 16 x 64 decoded samples (~200 MB on the study world)
  num_workers: 2                # DataLoader workers per device (augmentation runs in them)
  accelerator: auto             # Lightning: CPU here, GPU where there is one
  devices: auto                 # Lightning: several GPUs -> DDP (find_unused_parameters, as released)
  num_nodes: 1                  # machines training together, each with `devices` (docs/scale.md)
  precision: 32-true            # fp32, as released
  train_splits: [train]         # feature-store split values trained on
  val_splits: [val]             # ... and validated on (open-loop metrics)
  limit_train_batches: 35       # batches per epoch; null = the whole split (paper: null)
  limit_val_batches: null       # validation batches per epoch; null = the whole val split (the reported open-loop metrics cover it all)
  contrastive: true             # PLUTO's [anchor; positive; negative] batches + contrastive loss
  augmentation:                 # PLUTO's contrastive scenario generator
    state_noise: [1.0, 0.75, 0.35, 1.0, 0.5, 0.2, 0.1]  # +- bounds on x, y, yaw, v, a, steer, yaw rate (PLUTO)
    max_halvings: 5             # halve the noise up to 5 times until the ego collides with nobody (PLUTO)
    collision_agents: 10        # ... checked against the 10 nearest agents (PLUTO)
    drop_probability: 0.5       # positives drop agents with p = 0.5 (PLUTO)
    drop_fraction: [0.1, 1.0]   # ... a U(0.1, 1) share of the non-interacting, non-leading ones (PLUTO)
    interaction_max_steps: 40   # negative (a) removes agents with 0 < interaction label < 40 (PLUTO)
    insert_speed_scale: [0.0, 0.8]  # negative (c): inserted agent's speed x U(0, 0.8) (PLUTO)
    insert_shape_scale: [0.9, 1.1]  # ... and its (width, length) x U(0.9, 1.1) (PLUTO)
  metric_horizons_s: [1.0, 3.0, 5.0, 8.0]  # open-loop ADE / FDE horizons
  out_dir: data/train           # <out_dir>/<variant>/: last.ckpt, one checkpoint per epoch, model.pt
  reports_dir: reports/train    # <reports_dir>/<variant>.json (DVC metrics), <reports_dir>/<variant>/ (dvclive)
  log_every_n_steps: 1          # training-curve logging interval (steps)
  torch_threads: 1              # intra-op threads; 1 on small CPUs, where 2 threads beside the loader workers thrash (0 = torch default)

# --- analyze: relevance quantiles, pruning statistics, stationary progress, long tail (cafe_ad/analysis) ---
# Inputs are read where the other stages write them (train.out_dir, cache.out_dir, data/eval,
# data/split); a missing one is listed in reports/analysis.json, never filled in.
analyze:
  device: cpu                     # torch device of the model forward passes
  sample:                         # the fixed evaluation sample drawn from the feature cache
    seed: 0                       # the draw's seed
    splits: [val, test]           # never the training split
    per_type: 8                   # at most this many samples per scenario type
    batch_size: 16                # samples per forward pass (pruning keeps ceil(0.9 n) of the padded batch size)
  relevance:
    variants: [csfi, cafe]        # trained variants with a scenario classifier
    quantiles: [0.5, 0.6, 0.7, 0.8, 0.9]  # pi_o values of CSFI's schedule (CAFE-AD §3b)
    heatmap_quantile: 0.7         # pi_o of the Jaccard heatmap (one of the quantiles)
  pruning:
    variants: [cafe, apt]         # trained variants with an APT-Encoder; the first found is plotted
    distance_bins_m: [0, 5, 10, 15, 20, 30, 40, 60, 80, 120]  # distance-to-ego histogram edges (cache.radius_m = 120)
  bootstrap:
    seed: 0                       # resampling seed
    resamples: 2000               # bootstrap resamples per interval
    confidence: 0.95              # two-sided percentile interval
  stationary:                     # progress on static-type scenarios where the expert moves off
    observation: nonreactive      # CLS-NR runs
    split: stationary             # the mine stage's stationary set (static types, expert moves off)
    planners: {pluto: pluto, cafe: cafe}  # variant -> evaluate planner name; the first is the paired baseline
  long_tail:                      # per-type score vs the type's training count
    observation: nonreactive
    split: hard
    planners: {pluto: pluto, apt: apt, csfi: csfi, cafe: cafe}  # variant -> evaluate planner name
  per_type:                       # per-type Test14 score of each challenge type (reports/analysis/per_type_score.png)
    observation: nonreactive      # CLS-NR
    splits: [hard, random]        # one panel each
    planners:                     # label -> evaluate planner name, in the figure's order
      log replay: log_replay
      PDM-Closed: pdm_closed
      PLUTO w/o post.: pluto
      CAFE-AD w/o post.: cafe
      PLUTO hybrid: pluto_hybrid
      CAFE-AD hybrid: cafe_hybrid
  baseline_variant: pluto         # the long-tail gap of compared_variant is reported relative to this one
  compared_variant: cafe
  render:                         # bird's-eye-view pictures (cafe_ad/analysis/render.py)
    size_px: [800, 800]           # PNG width, height
    dpi: 100
    view_m: 50.0                  # half-width of the view around the ego

# --- report: reports/README.md, the paper-style tables (cafe_ad/stages/report.py) ---
report:
  table1:                         # Table I rows: [label, evaluate planner name]
    - [Log replay, log_replay]
    - [IDM, idm]
    - [PDM-Closed, pdm_closed]
    - [PLUTO w/o post., pluto]
    - [CAFE-AD w/o post., cafe]
    - [PLUTO (hybrid), pluto_hybrid]
    - [CAFE-AD (hybrid), cafe_hybrid]
  table1_splits: [hard, random]   # one Table I per mine-stage split (Test14-hard, Test14-random)
  table2:                         # Table II: the APT x CSFI ablation, [label, evaluate planner name]
    - ["PLUTO (no APT, no CSFI)", pluto]
    - [+ APT, apt]
    - [+ CSFI, csfi]
    - [CAFE-AD (APT + CSFI), cafe]
  table2_split: hard              # the ablation's split
  metrics_observation: reactive   # the run whose per-metric columns (Collisions ... Speed) the tables show
  interval_observations: [nonreactive, reactive]  # scores given a bootstrap interval over scenarios (analyze.bootstrap)
  pairs:                          # paired differences compared - baseline, [baseline, compared] evaluate planner names,
    - [pluto, cafe]               # on each Table I split where both ran (bootstrap over the shared scenarios)
    - [pluto_hybrid, cafe_hybrid]
    - [pluto, apt]
    - [pluto, csfi]

# --- notebooks: the report stage executes these and renders them to HTML (cafe_ad/report_notebooks) ---
notebooks:
  names: [relevance_quantiles, pruning_statistics, long_tail, curation]  # notebooks/<name>.ipynb
  out_dir: reports/notebooks    # <out_dir>/<name>.html, committed for the default run
  cell_timeout_s: 600           # per cell, while executing
  kernel: python3               # the Jupyter kernel that runs them (ipykernel)

# --- browse: the static site of simulated scenarios (cafe_ad/browse; `cafe-ad browse`) ---
# Opened from the file system (no server): <out_dir>/index.html, one page per (observation,
# scenario) showing two planners side by side; the pages are capped by max_pages.
browse:
  out_dir: reports/browser
  eval_dir: data/eval           # the evaluate stage's results tables (its EVAL_DIR), one per run
  max_pages: 20                 # scenario pages written (worst-scored first, one type at a time)
  frame_stride: 1               # draw every n-th simulated frame (1: all, 10 Hz)
  fail_below: 1.0               # a metric is listed as failing when its score is below this
  expert_planner: log_replay    # whose metrics are "the expert's" in the breakdown
  second_planner: pdm_closed    # the right-hand planner a page opens with (the left: the index row's)
  map_margin_m: 30.0            # map drawn around the ego and expert paths' bounding box
  map_simplify_m: 0.2           # polyline simplification tolerance of the drawn map
  xy_decimals: 1                # coordinates are written with 0.1 m resolution
  heading_decimals: 2           # headings with 0.01 rad resolution
  canvas_px: 480                # side of each planner's square BEV canvas
