// Internal to the adapter: modelDescription.xml and the GUID, both from the variable table.
#pragma once

#include "dany/fmu/model.hpp"

#include <string>

namespace dany::fmu {

// A fresh model and its checked variable table (the table points into the model).
struct DeclaredModel {
  std::unique_ptr<Model> model;
  VariableTable table;
};
DeclaredModel declare_model(const ModelInfo& info);

// The modelDescription.xml text of the registered model, with the given GUID.
std::string model_description_xml(const ModelInfo& info, const VariableTable& table, const std::string& guid);

// A deterministic GUID: a 128-bit hash of the model description without its GUID. The binary
// computes it at run time, the generator writes it into the XML: they agree by construction.
std::string model_guid(const ModelInfo& info);

}  // namespace dany::fmu
