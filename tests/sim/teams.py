"""The teams of the acceptance of every option on every team (docs/run-plan.md)."""

from __future__ import annotations

from pathlib import Path

#: Four robots mixing the schemes: robot 2 in l-psi to the leader, robot 3 in l-l to the
#: leader and robot 2, robot 4 in l-l to robots 2 and 3; sensing noise, a 4 ms delay with
#: 5 % loss and input bounds.
MIXED = """
name = "mixed-ladder-degraded"
model = "paper"
model_ll = "l-l"
radius = 0.05
duration = 1.0
dt = 1e-3
controller_period = 1e-3

[leader]
id = 1
pose = [0.5, 0.0, { pi = 0.5 }]
v = 0.5
w = 1.0

[[followers]]
id = 2
pose = [0.8, -0.4, 0.0]
desired = [0.3, { pi = 0.5 }]
leader = 1

[[followers]]
id = 3
pose = [1.0, 0.5, { pi = 1.0 }]
desired = [0.4, 0.4]
leader = [1, 2]

[[followers]]
id = 4
pose = [1.5, -0.1, { pi = 1.0 }]
desired = [0.5, 0.5]
leader = [2, 3]

[disturbance.leader]
amplitude = 0.5
omega = { pi = 2.0 }

[disturbance.follower]
amplitude = 0.2
omega = { pi = 1.0 }

[delta]
low = -0.15
high = 0.15
seed = 1

[sensing]
noise = { position = 0.002, angle = 0.005, rate = 0.01 }

[communication]
delay = 0.004
loss = 0.05

[actuators]
limit = [2.0, 20.0]
"""

#: A first-order team (the kinematic l-psi model, eq. 1) with noise and a lossy link.
KINEMATIC = """
name = "kinematic-degraded"
model = "kinematic"
radius = 0.05
duration = 1.0
dt = 1e-3
controller_period = 1e-3

[leader]
id = 1
pose = [0.5, 0.0, { pi = 0.5 }]
v = 0.5
w = 1.0

[[followers]]
id = 2
pose = [0.8, -0.4, 0.0]
desired = [0.13, { pi = 0.5 }]

[[followers]]
id = 3
pose = [1.0, 0.5, { pi = 1.0 }]
desired = [0.26, { pi = 0.5 }]

[delta]
low = -0.15
high = 0.15
seed = 1

[sensing]
noise = { position = 0.002, angle = 0.005, rate = 0.01 }

[communication]
delay = 0.002
loss = 0.1
"""


def write(tmp_path: Path, text: str, name: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path
