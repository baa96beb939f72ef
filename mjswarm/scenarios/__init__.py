"""Scenarios: what a task is (layouts, reward, termination, metrics, scene markers), apart from the
backends' motion and sensing. ``base`` holds the seam, ``registry`` the scenarios by name."""

from mjswarm.scenarios.base import Scenario, StepProgress
from mjswarm.scenarios.registry import SCENARIOS, ScenarioSections, make_scenario, scenario_type

__all__ = ["SCENARIOS", "Scenario", "ScenarioSections", "StepProgress", "make_scenario", "scenario_type"]
