"""A run: the plan (:mod:`.plan`), the backends behind one protocol (:mod:`.backends`), the
runner that handles progress, Ctrl-C and stop reasons once (:mod:`.run`), and the seam for
plants outside CasADi (:mod:`.plants`: the protocol and, in ``plants/<name>.py``, the
plants; :mod:`.controller`)."""
