// fbrl's exceptions as Python exceptions, and the shared conversion helpers.
//
//   fbrl.Error                    every error of fbrl (fbrl::Error)
//   fbrl.InvalidArgumentError     fbrl::InvalidArgument; also a ValueError
//   fbrl.ParseError               fbrl::ParseError (a malformed file); also a ValueError
//   fbrl.NumericalError           fbrl::NumericalError; also an ArithmeticError
//   fbrl.FileNotFoundError        a path that names no file; also the builtin FileNotFoundError
//
// The message is fbrl's own what().
#include <Python.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "common.hpp"

namespace fbrl::python {

void require_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw MissingFile("cannot open file '" + path + "'");
}

int checked_index(std::int64_t i, std::int64_t n, const char* what) {
  if (i < 0 || i >= n)
    throw InvalidArgument(std::string(what) + " " + std::to_string(i) + " outside [0, " +
                          std::to_string(n) + ")");
  return static_cast<int>(i);
}

std::int64_t integer_arg(const py::handle& value, const char* what) {
  // Integers and numpy integers (__index__); not bool, not float.
  PyObject* index = py::isinstance<py::bool_>(value) ? nullptr : PyNumber_Index(value.ptr());
  if (index == nullptr) {
    PyErr_Clear();
    throw InvalidArgument(std::string(what) + ": expected an integer, got " +
                          py::str(value.get_type().attr("__name__")).cast<std::string>());
  }
  const auto number = py::reinterpret_steal<py::object>(index);
  int overflow = 0;
  const long long i = PyLong_AsLongLongAndOverflow(number.ptr(), &overflow);
  if (overflow != 0)
    throw InvalidArgument(std::string(what) + " " + py::str(number).cast<std::string>() +
                          " is beyond the range of a 64-bit integer");
  return i;
}

std::string path_arg(const py::handle& value, const char* what) {
  if (py::isinstance<py::str>(value) || py::hasattr(value, "__fspath__")) {
    const py::object p = py::module_::import("os").attr("fspath")(value);
    if (py::isinstance<py::str>(p)) return p.cast<std::string>();
  }
  throw InvalidArgument(std::string(what) + ": expected a path (str or pathlib.Path), got " +
                        py::str(value.get_type().attr("__name__")).cast<std::string>());
}

int node_index(const bn::FactoredSpace& space, const py::handle& node, const char* what) {
  if (py::isinstance<py::str>(node)) return space.index_of(node.cast<std::string>());
  const std::int64_t i = integer_arg(node, what);
  return checked_index(i, space.num_variables(), what);
}

IntArray int_array(const py::handle& obj, const char* what) {
  const py::array a = py::module_::import("numpy").attr("asarray")(obj);
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u' && kind != 'b')
    throw InvalidArgument(std::string(what) + ": expected integers, got an array of dtype " +
                          py::str(a.dtype()).cast<std::string>());
  if (a.size() > 0 && a.dtype().itemsize() > static_cast<py::ssize_t>(sizeof(int))) {
    const py::int_ lo(a.attr("min")());
    const py::int_ hi(a.attr("max")());
    if (lo < py::int_(std::numeric_limits<int>::min()) ||
        hi > py::int_(std::numeric_limits<int>::max()))
      throw InvalidArgument(std::string(what) + ": values outside the range of int");
  }
  return IntArray::ensure(a);
}

py::array read_only(py::array a) {
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array_t<double> table_array(std::span<const double> values, std::span<const int> parent_cards,
                                int cardinality) {
  std::vector<py::ssize_t> shape(parent_cards.begin(), parent_cards.end());
  shape.push_back(cardinality);
  py::array_t<double> out(shape);
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

bn::Dataset dataset_from_array(const IntArray& data, const bn::FactoredSpace* space) {
  if (data.ndim() != 2)
    throw InvalidArgument("data: expected a 2-D array (rows x variables), got " +
                          std::to_string(data.ndim()) + " dimensions");
  const auto rows = data.shape(0);
  const auto cols = data.shape(1);
  const int* v = data.data();
  bn::FactoredSpace s;
  if (space != nullptr) {
    if (cols != space->num_variables())
      throw InvalidArgument("data: " + std::to_string(cols) + " columns for " +
                            std::to_string(space->num_variables()) + " variables");
    s = *space;
  } else {
    std::vector<int> cards(static_cast<std::size_t>(cols), 1);
    for (py::ssize_t i = 0; i < rows * cols; ++i)
      cards[static_cast<std::size_t>(i % cols)] =
          std::max(cards[static_cast<std::size_t>(i % cols)], v[i] + 1);
    std::vector<bn::Variable> vars;
    for (py::ssize_t j = 0; j < cols; ++j)
      vars.push_back({"X" + std::to_string(j), cards[static_cast<std::size_t>(j)], {}});
    s = bn::FactoredSpace(std::move(vars));
  }
  for (py::ssize_t i = 0; i < rows * cols; ++i) {
    const int c = s.cardinality(static_cast<int>(i % cols));
    if (v[i] < 0 || v[i] >= c)
      throw InvalidArgument("data: row " + std::to_string(i / cols) + ", column " +
                            std::to_string(i % cols) + " ('" +
                            s.variable(static_cast<int>(i % cols)).name + "'): value " +
                            std::to_string(v[i]) + " outside [0, " + std::to_string(c) + ")");
  }
  bn::Dataset d(std::move(s));
  d.values.assign(v, v + rows * cols);
  return d;
}

namespace {
// The exception types, created once by register_errors and kept alive by the module's
// attributes (the translator below must be a plain function: no captures).
PyObject* g_error = nullptr;
PyObject* g_invalid = nullptr;
PyObject* g_parse = nullptr;
PyObject* g_numerical = nullptr;
PyObject* g_missing = nullptr;

void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const MissingFile& e) {
    PyErr_SetString(g_missing, e.what());
  } catch (const ParseError& e) {
    PyErr_SetString(g_parse, e.what());
  } catch (const InvalidArgument& e) {
    PyErr_SetString(g_invalid, python_names(e.what()).c_str());
  } catch (const NumericalError& e) {
    PyErr_SetString(g_numerical, e.what());
  } catch (const Error& e) {
    PyErr_SetString(g_error, e.what());
  }
}
}  // namespace

void register_errors(py::module_& m) {
  PyObject* error = PyErr_NewExceptionWithDoc("fbrl.Error", "Base class of every fbrl error.",
                                              PyExc_Exception, nullptr);
  auto derived = [&](const char* name, const char* doc, PyObject* builtin) {
    PyObject* bases = PyTuple_Pack(2, error, builtin);
    PyObject* type = PyErr_NewExceptionWithDoc(name, doc, bases, nullptr);
    Py_DECREF(bases);
    return type;
  };
  PyObject* invalid = derived("fbrl.InvalidArgumentError",
                              "A bad argument or parameter (also a ValueError).", PyExc_ValueError);
  PyObject* parse =
      derived("fbrl.ParseError", "A malformed file (also a ValueError).", PyExc_ValueError);
  PyObject* numerical =
      derived("fbrl.NumericalError", "A numerical failure (also an ArithmeticError).",
              PyExc_ArithmeticError);
  PyObject* missing = derived("fbrl.FileNotFoundError",
                              "A path that names no file (also the builtin FileNotFoundError).",
                              PyExc_FileNotFoundError);
  m.attr("Error") = py::reinterpret_steal<py::object>(error);
  m.attr("InvalidArgumentError") = py::reinterpret_steal<py::object>(invalid);
  m.attr("ParseError") = py::reinterpret_steal<py::object>(parse);
  m.attr("NumericalError") = py::reinterpret_steal<py::object>(numerical);
  m.attr("FileNotFoundError") = py::reinterpret_steal<py::object>(missing);
  g_error = error;
  g_invalid = invalid;
  g_parse = parse;
  g_numerical = numerical;
  g_missing = missing;
  py::register_exception_translator(&translate);
}

}  // namespace fbrl::python
