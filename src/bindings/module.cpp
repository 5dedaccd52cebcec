// module.cpp: the napose._core extension module.
#include "bindings.hpp"

NB_MODULE(_core, m) {
  m.doc() = "napose's C++ core (use the napose package rather than this module directly)";
  napose::bindings::register_solve(m);
  napose::bindings::register_diagnostics(m);
  napose::bindings::register_camera(m);
  napose::bindings::register_batch(m);
  napose::bindings::register_estimate(m);
  napose::bindings::register_refine(m);
  napose::bindings::register_focal(m);
}
