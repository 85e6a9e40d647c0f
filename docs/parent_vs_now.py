import time

from sim import load_scenario
from sim.physics.loop import DynamicOptions, simulate_dynamic

scenario = load_scenario("scenario2").with_variant("clearance")
options = DynamicOptions(dt=scenario.dt)
for name in ("lyapunov", "cbf", "apf"):
    s = scenario.with_law(name)
    law = s.control_law()
    simulate_dynamic(s, law, 0.01, options)  # compiled or loaded: not timed
    best = {}
    for t_final in (options.dt, 30.0):
        for _ in range(5):
            start = time.perf_counter()
            simulate_dynamic(s, law, t_final, options)
            best[t_final] = min(best.get(t_final, 1e9), time.perf_counter() - start)
    print(name, f"{1e6 * (best[30.0] - best[options.dt]) / 30_000:.2f} us a step")
