"""Ablation grids: sim-fidelity knobs, transfer between backends, scalability, thesis reproduction.

``grid`` (the YAML spec) -> ``cells`` (trainings and evaluations) -> ``runner`` (local pool or
Ray) -> ``store`` (one JSON per cell) -> ``report`` (markdown, CSV, PNGs).
"""
