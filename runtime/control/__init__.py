"""The followers' control law (:mod:`.law`): eq. 16-21 for every scheme and order."""
