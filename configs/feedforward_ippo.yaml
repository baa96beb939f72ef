# configs/feedforward.yaml with independent critics (IPPO): commit 2ec1656's configs/ippo.yaml, the base of the
# IPPO study grids.
base: feedforward.yaml
env:
  occupancy_grid: false
algo:
  name: ippo
