# The simulation core: pure computation, linking Eigen only.
add_library(drape_core
  src/accelerations.cpp
  src/cloth.cpp
  src/cloth_contact.cpp
  src/contact_pairs.cpp
  src/contact_geometry.cpp
  src/discrete_gradient.cpp
  src/forces.cpp
  src/frame.cpp
  src/health.cpp
  src/implicit.cpp
  src/integrator.cpp
  src/jacobian.cpp
  src/lattice_system.cpp
  src/material.cpp
  src/obstacle.cpp
  src/patch_tree.cpp
  src/scenes.cpp
  src/shape.cpp
  src/simulation.cpp
  src/sleep.cpp
  src/snapshot.cpp
  src/stability.cpp
  src/stepper.cpp
)
add_library(drape::core ALIAS drape_core)
target_include_directories(drape_core PUBLIC include PRIVATE src)
target_link_libraries(drape_core PUBLIC Eigen3::Eigen)
target_compile_features(drape_core PUBLIC cxx_std_17)
drape_target_defaults(drape_core)
