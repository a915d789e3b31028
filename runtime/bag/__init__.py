"""ROS 2 bags (MCAP storage) of simulated runs, and the Foxglove layout to view them.

- :mod:`~runtime.bag.writer`: :func:`write_bag`, one run's log as standard ROS 2
  messages stamped with simulation time; :func:`bag_name`;
- :mod:`~runtime.bag.layout`: ``foxglove-layout.json``, a 3D panel of the robots and
  plots of e_l, e_psi and u per follower;
- :mod:`~runtime.bag.results`: :func:`write_bags`, the bags and layout of a results
  folder's logs (``formation simulate --bag``, ``formation bag``).
"""

from runtime.bag.results import BAG_REQUIREMENT, write_bags

__all__ = ["BAG_REQUIREMENT", "write_bags"]
