// The extension module fbrl._fbrl: one submodule per Python module of the package (bn, domains,
// agents, experiments), re-exported with their pure-Python parts by python/fbrl/*.py.
#include "common.hpp"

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
}
