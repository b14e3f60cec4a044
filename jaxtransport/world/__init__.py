"""The 2D rigid-body world: geometry, contacts, ground friction, wheel drive."""
