"""A model as the runtime uses it: resolved once, loaded once per process (:mod:`.loader`)."""
