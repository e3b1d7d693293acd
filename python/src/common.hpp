// Shared helpers of the fbrl Python extension: numpy conversions, the error types and the
// registration functions of the submodules.
//
// The bindings wrap the C++ library; they add no algorithm of their own. Long calls release the
// GIL (py::gil_scoped_release); their objects are then used by one thread only, as in C++.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::python {

namespace py = pybind11;

/// A path argument that names no file: becomes fbrl.FileNotFoundError (also a Python
/// FileNotFoundError). The message is fbrl's own ("cannot open file '...'").
class MissingFile : public Error {
 public:
  using Error::Error;
};

/// Throws MissingFile unless `path` exists (checked before the library opens it, so a missing
/// file is told apart from an unreadable or malformed one).
void require_file(const std::string& path);

/// `i` when 0 <= i < n; otherwise InvalidArgument "<what> <i> outside [0, n)" (`what` names the
/// keyword). Bindings take indices as int64 and check them here before any array is read.
int checked_index(std::int64_t i, std::int64_t n, const char* what);

/// An integer argument (int or numpy integer; bool and float refused), InvalidArgument naming
/// `what` otherwise or beyond int64.
std::int64_t integer_arg(const py::handle& value, const char* what);

/// A path argument: str or os.PathLike (pathlib.Path), as text; InvalidArgument naming `what`
/// otherwise.
std::string path_arg(const py::handle& value, const char* what);

/// A node given as a name (looked up in `space`) or an index (checked against its size); `what`
/// names the keyword in the message. Any other type, or an integer beyond int64, is refused.
int node_index(const bn::FactoredSpace& space, const py::handle& node, const char* what);

/// A C-contiguous int array (any integer dtype is converted; floats are refused).
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

/// `obj` as an IntArray: refuses non-integer dtypes and values outside int's range
/// (InvalidArgument naming `what`) instead of truncating them.
IntArray int_array(const py::handle& obj, const char* what);

/// Read-only view flag on a fresh array (the true model and the belief are not writable from
/// Python: changing a copy would silently do nothing).
py::array read_only(py::array a);

/// A CPT as an array of shape (parent cardinalities..., node cardinality), parents in the
/// network's order, from a row-major table of num_configs x cardinality values (first parent
/// most significant, as bn's mixed radix).
py::array_t<double> table_array(std::span<const double> values, std::span<const int> parent_cards,
                                int cardinality);

/// A dataset from a 2-D int array. `space`: the columns' variables (their cardinalities bound the
/// values); without one, column j is named "X<j>" with cardinality max + 1 (at least 1).
/// InvalidArgument on a wrong shape or a value out of range, naming the row and column.
bn::Dataset dataset_from_array(const IntArray& data, const bn::FactoredSpace* space);

/// `message` with the command line's flags ("--discount") as Python keywords ("discount").
std::string python_names(const std::string& message);

void register_errors(py::module_& m);
void register_bn(py::module_& m);
void register_domains(py::module_& m);
void register_agents(py::module_& m);
void register_python_model(py::module_& m);
void register_experiments(py::module_& m);

}  // namespace fbrl::python
