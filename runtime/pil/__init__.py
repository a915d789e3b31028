"""Processor-in-the-loop: the follower controllers on emulated Cortex-M boards.

- :mod:`~runtime.pil.machines`: the six QEMU boards (core, compiler flags, memory map,
  link, counter);
- :mod:`~runtime.pil.protocol`: the framed serial protocol (CRC-16) between host and target;
- :mod:`~runtime.pil.firmware`: the firmware's files (``templates/pil/*.jinja``)
  and their build for a board and the host twin;
- :mod:`~runtime.pil.target`: a running target (QEMU, or the host twin) and its link;
- :mod:`~runtime.pil.backend`: ``formation simulate --backend pil``: the plant, the
  leader and the log on the host, each follower's ``fsmc_step`` on the target;
- :mod:`~runtime.pil.cost`: instructions per ``fsmc_step`` under QEMU's ``-icount``
  and the stack high-water mark;
- :mod:`~runtime.pil.equivalence`: a board's run against its host twin and the Python
  backend;
- :mod:`~runtime.pil.matrix`: the cost per board and real type, its baseline
  (``docs/targets.json``) and the regression gate.
"""
