"""The CAN side: the codec of protocol/flexjoint.dbc, links to a bus, the in-process bus, bus load."""
