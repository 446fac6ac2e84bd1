// numpy arrays over buffers the C++ side filled: the array takes the vector over (moved into the
// array's owner, freed with it), so nothing is copied.
#pragma once

#include <utility>
#include <vector>

#include <pybind11/numpy.h>

namespace offroad::python {

/// A numpy array of `shape` over `values`, which it takes over. Call with the GIL held.
template <typename T>
pybind11::array_t<T> take_array(std::vector<T>&& values, std::vector<pybind11::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  pybind11::capsule owner(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return pybind11::array_t<T>(std::move(shape), owned->data(), owner);
}

}  // namespace offroad::python
