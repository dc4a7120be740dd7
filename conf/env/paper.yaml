# The paper's default scenario (SPEC §1–§9). Units in the key names; see docs/configuration.md.
num_uavs: 5
num_devices: 15
area_m: 200.0
uav_altitude_m: 50.0
bs_height_m: 25.0
max_step_m: 2.0            # metres per slot (resolved, SPEC §1); 0.02 is the literal reading
min_separation_m: 10.0
coverage_radius_m: 60.0
layout:
  devices: null            # [[x, y], ...] to fix device positions
  uavs: null               # [[x, y], ...] to fix UAV start positions
episode_slots: 100
slot_s: 0.001
task_data_kb: [20.0, 50.0] # KB, 1 KB = 8192 bit
task_cycles: [3.0e6, 3.0e7]
offload_ratio: 0.5         # λ
output_ratio: 0.1          # μ
uav_compute: true          # false: relay-only ("network without UAV")
hop1_subcarriers: 4        # F, shared by the whole network
hop1_bandwidth_hz: 2.0e7
device_power_w: 0.1
noise_w: 1.0e-13
beta0: 1.0e-5
uav_cpu_hz: 5.0e9
bs_cpu_hz: 3.0e10
hop2_subcarriers: 3        # L
hop2_bandwidth_hz: 2.0e7
uav_power_w: 1.0
noma_users: 2              # 1 = OFDMA
fading: true
reward_scale_slots: 10.0
collision_penalty: 0.1
obs_aoi_scale_slots: 20.0
uav_reward: voronoi        # UAV reward: voronoi (own Voronoi cell, SPEC §9) or team (all devices)
