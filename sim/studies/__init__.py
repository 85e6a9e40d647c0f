"""Studies made of many runs: compare, sweep/, stress, parallel and demo.

May import everything below them (runner, physics, integrate, outputs); nothing of the
command line.
"""
