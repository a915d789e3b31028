"""Plants a run can close its loop on, behind one protocol (:mod:`runtime.sim.plants`)."""
