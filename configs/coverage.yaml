# The coverage scenario (mjswarm/scenarios/coverage.py): sweep the free ground with each rover's 5 m
# mapping footprint; reward = the percentage points of free area a rover newly covers, shared per
# env.reward_type (mixed here); metric = % of the free area covered. The default learner and the
# budget of quick.yaml (800k agent-samples, then a 10-episode evaluation).
#   mjswarm-train --config coverage --out runs/coverage
base: quick.yaml
env:
  scenario: coverage
