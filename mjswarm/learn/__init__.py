"""Learner: networks, rollout storage, MAPPO/IPPO update, evaluation."""
