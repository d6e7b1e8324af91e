# %% [markdown]
# # saltation from Python: one grain under the paper's run C-3
#
# A plain script in notebook style (each `# %%` is a cell; VS Code and Jupytext open it as a
# notebook). Needs `pip install ./python` (numpy; pandas and matplotlib optional). Writes
# `sh_vs_time.png` into the working directory when matplotlib is installed.

# %%
from pathlib import Path

import saltation

ROOT = Path(__file__).resolve().parents[1]
scene = saltation.Scene.from_toml(ROOT / "scenes" / "C-3.toml")
print(scene.to_toml())

# %% Run it: 10 s of one 6 mm grain (s = 1.08, u* = 4.29 cm/s), seed 1.
run = saltation.run(scene, seed=1)
stats = run.summary["stats"]
print(run)
print(f"mean SH/D = {stats['sh_over_d']['mean']:.3f} over {stats['sh_over_d']['n']} counted hops")
print(f"mean SV/u* = {stats['sv_over_ustar']['mean']:.3f}")

# %% The hops: a DataFrame with pandas, else a dict of numpy arrays (same columns).
hops = run.hops
t = hops["t_takeoff"]          # s
sh_mm = hops["sh"] * 1e3       # m -> mm
counted = hops["counted"]
print(hops.head() if hasattr(hops, "head") else {k: v[:5] for k, v in hops.items()})

# %% SH against time, counted hops filled (matplotlib if installed).
try:
    import matplotlib

    matplotlib.use("Agg")  # headless; drop this line in a notebook
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
else:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, sh_mm, color="0.6", lw=0.8)
    ax.plot(t[counted], sh_mm[counted], "o", label="counted hops")
    ax.plot(t[~counted], sh_mm[~counted], "o", mfc="none", label="not counted (the first three: hop < 3)")
    ax.set_xlabel("take-off time t (s)")
    ax.set_ylabel("saltation height SH (mm)")
    ax.set_title("Run C-3, one grain, seed 1")
    ax.legend()
    fig.tight_layout()
    fig.savefig("sh_vs_time.png", dpi=120)
    print("wrote sh_vs_time.png")
