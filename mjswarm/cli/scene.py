"""mjswarm-scene: write the MuJoCo scene of a config's layout as MJCF that MuJoCo's viewer opens.

mjswarm-scene --config FILE [--set k=v ...] --seed S --out scene.xml
(view it with: python -m mujoco.viewer --mjcf scene.xml)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from mjswarm.cli.common import add_config_args, check_output, check_seed
from mjswarm.config import ConfigError, load_config
from mjswarm.envs.mujoco.scene import build_scene
from mjswarm.layout import LayoutGenerator
from mjswarm.scenarios import make_scenario


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-scene", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_args(p)
    p.add_argument("--seed", type=int, default=None,
                   help="layout seed (fixed mode: env.layout.seed; rich mode: the draw); default: the config's")
    p.add_argument("--out", required=True, help="MJCF file to write")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_seed(args.seed)
        out = check_output(args.out, "--out")
        overrides = list(args.overrides)
        if args.seed is not None:
            overrides.append(f"env.layout.seed={args.seed}")
        env = load_config(args.config, overrides).env
        generator = LayoutGenerator(env.layout, env.num_agents, env.rover_radius)
        scenario = make_scenario(env, 1, generator.capacity()[0])  # the scenario's layout (coverage: no targets)
        layout = scenario.sample_layout(generator, np.random.default_rng(env.layout.seed))
        scene = build_scene(layout, env)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out.write_text(scene.to_xml())
    print(f"wrote {out}: {len(layout.agents)} rovers ({env.mujoco.rover}), {len(layout.targets)} targets, "
          f"{len(layout.obstacles)} rocks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
