// The extension module fbrl._fbrl: one submodule per Python module of the package (bn, domains,
// agents, experiments), re-exported with their pure-Python parts by python/fbrl/*.py.
#include <cstdlib>
#include <cstring>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "common.hpp"

namespace {

namespace py = pybind11;

// The parameters of a signature line, split at the commas outside brackets and quotes.
std::vector<std::string> split_parameters(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  char quote = 0;
  for (char c : text) {
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '(' || c == '[' || c == '{') {
      ++depth;
    } else if (c == ')' || c == ']' || c == '}') {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(cur);
      cur.clear();
      continue;
    }
    cur += c;
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(' ');
  const auto e = s.find_last_not_of(' ');
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

// pybind11 writes a method's signature as the first line of its docstring, "name(self: T, a:
// int = 1) -> R", which inspect.signature cannot read. CPython reads a builtin's signature
// from a docstring that starts "name(self, a=1)\n--\n\n" (its __text_signature__). This is
// that line for `doc`, or nothing when a parameter is variadic (an overloaded method) or a
// default is not a Python literal inspect could evaluate.
std::optional<std::string> text_signature(const std::string& doc) {
  static const std::regex line(R"(^(\w+)\((.*)\) -> [^\n]*)");
  static const std::regex literal(
      R"(^(None|True|False|-?[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?|'[^'\\]*'|"[^"\\]*")$)");
  std::smatch m;
  const std::string first = doc.substr(0, doc.find('\n'));
  if (!std::regex_match(first, m, line)) return std::nullopt;
  std::string out = m[1].str() + "(";
  bool first_parameter = true;
  for (const std::string& item : split_parameters(m[2].str())) {
    const std::string p = trimmed(item);
    if (p == "*") {  // the keyword-only marker
      out += first_parameter ? "*" : ", *";
      first_parameter = false;
      continue;
    }
    if (p.empty() || p[0] == '*') return std::nullopt;
    const std::string name = trimmed(p.substr(0, p.find(':')));
    // Plain `self`, not CPython's `$self`: a pybind11 function's __self__ is its record (a
    // capsule), so inspect would take `$self` as bound already and drop it twice.
    std::string text = name;
    const auto eq = p.find(" = ");
    if (eq != std::string::npos) {
      const std::string value = trimmed(p.substr(eq + 3));
      if (!std::regex_match(value, literal)) return std::nullopt;
      text += "=" + value;
    }
    out += (first_parameter ? "" : ", ") + text;
    first_parameter = false;
  }
  return out + ")\n--\n\n";
}

// Prefixes a compiled function's docstring with its text-signature line, when it has one.
void add_text_signature(PyObject* function) {
  if (!PyCFunction_Check(function)) return;
  PyMethodDef* def = reinterpret_cast<PyCFunctionObject*>(function)->m_ml;
  if (def->ml_doc == nullptr) return;
  const std::string doc = def->ml_doc;
  const auto signature = text_signature(doc);
  if (!signature) return;
  // pybind11 owns ml_doc as a strdup'ed string and frees it with std::free (it edits it the
  // same way when it adds an overload).
  const std::string text = *signature + doc;
  char* copy = static_cast<char*>(std::malloc(text.size() + 1));
  if (copy == nullptr) throw std::bad_alloc();
  std::memcpy(copy, text.c_str(), text.size() + 1);
  std::free(const_cast<char*>(def->ml_doc));
  def->ml_doc = copy;
}

// Gives every function of `module` and every method of its classes a signature
// inspect.signature reads, once, when the module is created: the docstring gains the
// text-signature line (help() and __doc__ still show pybind11's typed line). Calls are
// untouched, so nothing costs more per call.
void add_text_signatures(const py::module_& module) {
  for (const auto& item : module.attr("__dict__").cast<py::dict>()) {
    const py::handle value = item.second;
    if (PyCFunction_Check(value.ptr())) add_text_signature(value.ptr());
    if (!PyType_Check(value.ptr())) continue;
    for (const auto& member : value.attr("__dict__").cast<py::dict>()) {
      if (PyInstanceMethod_Check(member.second.ptr()))
        add_text_signature(PyInstanceMethod_GET_FUNCTION(member.second.ptr()));
    }
  }
}

}  // namespace

PYBIND11_MODULE(_fbrl, m) {
  namespace fp = fbrl::python;
  m.doc() =
      "The compiled core of the fbrl package (use fbrl.bn, fbrl.domains, fbrl.agents, "
      "fbrl.experiments).";
  m.attr("__version__") = FBRL_VERSION_STRING;
  fp::register_errors(m);
  auto bn = m.def_submodule("bn", "Bayes nets: BIF files, sampling, BD scores, structure MCMC.");
  fp::register_bn(bn);
  auto domains = m.def_submodule("domains", "The domains of `fbrl run` as environments.");
  fp::register_domains(domains);
  auto agents = m.def_submodule("agents", "The agents of `fbrl run`, driven step by step.");
  fp::register_agents(agents);
  fp::register_python_model(agents);
  auto experiments = m.def_submodule("experiments", "The experiment runner of `fbrl run`.");
  fp::register_experiments(experiments);
  for (const py::module_* sub : {&bn, &domains, &agents, &experiments}) add_text_signatures(*sub);
}
