# tetmesh: not implemented yet (see the tracker).
