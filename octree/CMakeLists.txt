# octree: see DESIGN.md; targets are added here as the stage lands.
