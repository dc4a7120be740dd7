# The example heuristic of docs/guides/add-an-algorithm.md (docs/examples/hover.py registers
# its class): found through hydra.searchpath, it makes `algo=hover` a sweep policy.
name: hover
