# hexmesh: not implemented yet (see the tracker).
