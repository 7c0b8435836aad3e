"""Learn a Gymnasium environment once, then drive it to goals of your choice.

    python examples/gym_goals.py                 # FrozenLake 8x8, then Taxi
    python examples/gym_goals.py --steps 20000 --seed 3

asad explores each environment model-free (only env.reset and env.step),
learning the number of steps and the first action from every state it
visited to every other. No goal is known while it learns. Afterwards any
goal is one table look-up per step away: no planning, no retraining.
"""

import argparse
import time

import gymnasium as gym

import asad.gym


def frozen_lake(steps: int, seed: int, quiet: bool) -> None:
    env = gym.make("FrozenLake-v1", is_slippery=False, map_name="8x8")
    began = time.perf_counter()
    table = asad.gym.learn(env, steps=steps, seed=seed, explore="frontier", consolidate=True)
    print(
        f"FrozenLake 8x8: learned {len(table)} states in {steps} steps "
        f"({time.perf_counter() - began:.2f} s)"
    )
    desc = env.unwrapped.desc.astype(str)  # only to draw the map
    if not quiet:
        print("\n".join("  " + "".join(row) for row in desc))
    moves = "LDRU"  # FrozenLake's actions 0..3
    obs, _ = env.reset(seed=seed)
    # A tour: the far corner of the top row, the bottom-left tile, then the goal G.
    for goal in (7, 56, 63):
        pi = asad.gym.policy(table, goal)
        path = asad.gym.drive(env, table, goal, obs)
        actions = "".join(moves[pi(s)] for s in path[:-1])
        assert len(path) - 1 == table.distance(path[0], goal)
        print(f"  {path[0]:2d} -> {goal:2d}: {len(path) - 1:2d} steps  {actions}")
        obs = path[-1]


def taxi(steps: int, seed: int, quiet: bool) -> None:
    env = gym.make("Taxi-v4")
    began = time.perf_counter()
    table = asad.gym.learn(env, steps=steps, seed=seed, explore="frontier", consolidate=True)
    print(f"Taxi: learned {len(table)} states in {steps} steps ({time.perf_counter() - began:.2f} s)")
    u = env.unwrapped
    names = ["South", "North", "East", "West", "Pickup", "Dropoff"]
    obs, _ = env.reset(seed=seed)
    row, col, passenger, destination = u.decode(obs)
    print(f"  start: taxi at ({row},{col}), passenger at {passenger}, destination {destination}")
    # Goals of our own, not the task's: drive to each corner with the
    # passenger aboard (passenger index 4), then deliver.
    for r, c in [(0, 0), (4, 4), (0, 4)]:
        goal = u.encode(r, c, 4, destination)
        if table.distance(obs, goal) == float("inf"):
            raise SystemExit(f"no path to {goal} learned: learn longer")
        pi = asad.gym.policy(table, goal)
        path = asad.gym.drive(env, table, goal, obs)
        acts = [names[pi(s)] for s in path[:-1]]
        shown = " ".join(acts) if not quiet else f"{len(acts)} actions"
        print(f"  to ({r},{c}) with the passenger: {len(path) - 1} steps: {shown}")
        obs = path[-1]
    # The task's own goal: the passenger at the destination. Delivering ends
    # the episode, so the last step reports termination: drive() returns on
    # arrival, before looking at that flag.
    locs = u.locs
    dr, dc = locs[destination]
    goal = u.encode(dr, dc, destination, destination)
    path = asad.gym.drive(env, table, goal, obs)
    print(f"  delivered in {len(path) - 1} more steps")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=30_000, help="exploration steps per environment")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quiet", action="store_true", help="less output")
    args = parser.parse_args()
    frozen_lake(args.steps, args.seed, args.quiet)
    taxi(args.steps, args.seed, args.quiet)


if __name__ == "__main__":
    main()
