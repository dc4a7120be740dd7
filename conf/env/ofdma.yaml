# Hop 2 over OFDMA: one UAV per subcarrier.
defaults:
  - paper
  - _self_
noma_users: 1
