"""LCM: the message types of protocol/lcm/flexjoint.lcm, event logs, live publishing, the monitor, the bridge."""
