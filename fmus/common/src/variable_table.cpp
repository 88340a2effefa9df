#include "dany/fmu/model.hpp"

#include <set>
#include <stdexcept>

namespace dany::fmu {

bool Variable::has_start() const {
  switch (causality) {
    case Causality::Parameter:
    case Causality::Input:
      return true;
    case Causality::CalculatedParameter:
    case Causality::Output:
    case Causality::Local:
      return initial == Initial::Exact;
  }
  return false;
}

Variable& VariableTable::push(std::string name, Type type, Causality causality) {
  Variable v;
  v.name = std::move(name);
  v.type = type;
  v.causality = causality;
  if (causality == Causality::Parameter || causality == Causality::CalculatedParameter) {
    v.variability = Variability::Fixed;
  } else {
    v.variability = type == Type::Real ? Variability::Continuous : Variability::Discrete;
  }
  vars_.push_back(std::move(v));
  return vars_.back();
}

void VariableTable::check() const {
  std::set<std::string> names, inputs;
  for (const Variable& v : vars_) {
    if (!names.insert(v.name).second) throw std::logic_error("duplicate variable name '" + v.name + "'");
    if (v.causality == Causality::Input) inputs.insert(v.name);
    if (v.type != Type::Real && v.variability == Variability::Continuous) {
      throw std::logic_error("variable '" + v.name + "' is not Real and cannot be continuous");
    }
    if ((v.causality == Causality::Parameter || v.causality == Causality::CalculatedParameter) &&
        v.variability != Variability::Fixed && v.variability != Variability::Tunable) {
      throw std::logic_error("parameter '" + v.name + "' must be fixed or tunable");
    }
    if ((v.causality == Causality::Input || v.causality == Causality::Parameter) && v.initial == Initial::Calculated) {
      throw std::logic_error("'" + v.name + "' is a parameter or input and cannot have initial = calculated");
    }
    if (v.causality == Causality::CalculatedParameter && v.initial == Initial::Exact) {
      throw std::logic_error("calculated parameter '" + v.name + "' cannot have initial = exact");
    }
  }
  for (const Variable& v : vars_) {
    if (!v.dependencies) continue;
    if (v.causality != Causality::Output) {
      throw std::logic_error("variable '" + v.name + "' declares dependencies but is not an output");
    }
    for (const std::string& d : *v.dependencies) {
      if (!inputs.count(d)) throw std::logic_error("output '" + v.name + "' depends on '" + d + "', which is not an input");
    }
  }
}

}  // namespace dany::fmu
