#!/usr/bin/env python3
"""Writes a random 8-connected Moving AI map (docs/scale.md's r90, r130, r236).

    python3 scripts/random_octile_map.py WIDTH HEIGHT DENSITY SEED > r130.map

Each cell is blocked ('@') with probability DENSITY, drawn from Python's
random.Random(SEED) row by row; free cells are '.'. docs/scale.md used
90 90 0.1 1 (7,281 free cells), 130 130 0.1 1 (15,153) and 236 236 0.1 1
(50,093).
"""
import random
import sys

width, height, density, seed = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
r = random.Random(seed)
rows = ["".join("@" if r.random() < density else "." for _ in range(width)) for _ in range(height)]
sys.stdout.write(f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n")
