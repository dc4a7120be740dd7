# The example algorithm of docs/guides/add-an-algorithm.md: MADDPG whose critics minimise the
# Huber loss of their TD errors. Found through hydra.searchpath; its types and loss are
# registered by docs/examples/maddpg_huber.py (imports=[docs/examples/maddpg_huber.py]).
name: maddpg_huber
critic_lr: 1.0e-3
max_grad_norm: null
compile_update: false
huber_delta: 1.0          # |TD error| where the loss turns from quadratic to linear
