# A scenario of the guide docs/guides/add-a-scenario.md: 30 devices, OFDMA at hop 2,
# slower UAVs, smaller tasks. It inherits the default scenario (conf/env/paper.yaml,
# found through hydra.searchpath) and sets only what differs.
defaults:
  - paper
  - _self_
num_devices: 30
noma_users: 1              # 1 = OFDMA, 2 = PD-NOMA
max_step_m: 1.0            # metres per slot
task_data_kb: [10.0, 30.0] # [lo, hi], KB (1 KB = 8192 bit)
