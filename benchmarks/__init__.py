"""The benchmarks, each a ratio measured side by side in one process, and their targets:
outside the package they measure (as NumPy and SciPy keep theirs), so that none of their
code or their solvers (DAQP, quadprog, proxsuite) installs with it.

`python -m benchmarks` (`benchmarks.cli`, from the project's root) and `make bench` run
them; nothing else does.
Figures are ratios of runs made in the same process, interleaved, the fastest of a few
counting, because the machines are shared and noisy; a target is met or missed by the
ratio printed beside it, never by a test.

- `targets`: every benchmark's targets, in one table (`TARGETS`), and their verdicts;
- `physics`: the closed loop against bare `mj_step` loops, the laws against each other,
  start-up, independent runs on 1 and 2 workers;
- `qp_solvers`: the CBF filter's QPs solved by each QP library;
- `maps`: the batched kinematic map against per-start LSODA, and a physics map against
  its floor, its scaling, Dask and `mujoco.batch.Batch` (`batch_way`);
- `render`: the video pipeline against bare MuJoCo renders.

May import everything of `sim` and `controller`; neither imports anything of it.
"""
