# The paper's "network without UAV": no MEC at the UAVs, the BS does all the work.
defaults:
  - paper
  - _self_
uav_compute: false
