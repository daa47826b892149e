"""What ``verify`` checks besides the simulation: one report row (``report``) and every body's authored mass
properties against its own geometry (``masses``)."""
