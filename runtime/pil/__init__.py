"""Processor-in-the-loop: the follower controllers on an emulated Cortex-M4.

- :mod:`~runtime.pil.protocol`: the framed serial protocol (CRC-16) between host and target;
- :mod:`~runtime.pil.firmware`: the firmware's files (``templates/fsmc_firmware_*.jinja``)
  and their build for QEMU's ``mps2-an386`` and the host twin;
- :mod:`~runtime.pil.target`: a running target (QEMU, or the host twin) and its link;
- :mod:`~runtime.pil.backend`: ``formation simulate --backend pil``: the plant, the
  leader and the log on the host, each follower's ``fsmc_step`` on the target;
- :mod:`~runtime.pil.cost`: instructions per ``fsmc_step`` under QEMU's ``-icount``
  and the stack high-water mark.
"""
