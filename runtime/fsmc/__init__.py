"""The follower controller ``fsmc_step`` as C (eq. 11-21): its return codes, defaults,
struct sizes, the model's C (eq. 4-7) and the rendering of ``fsmc_controller.{h,c}``.
Shared by the embedded export (:mod:`runtime.export`) and the C simulation backend
(:mod:`runtime.sim.csim`)."""
