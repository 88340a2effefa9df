// The modelDescription.xml generator of one FMU: linked with the FMU's model binding, it prints
// the description derived from the variable table. Usage: <generator> [output.xml]
// With a file name the file is only rewritten when its content changes (keeps builds incremental).
#include "model_description.hpp"

#include <exception>
#include <fstream>
#include <iostream>
#include <sstream>

int main(int argc, char** argv) {
  try {
    const dany::fmu::ModelInfo& info = dany::fmu::registered_model();
    const dany::fmu::DeclaredModel declared = dany::fmu::declare_model(info);
    const std::string xml = dany::fmu::model_description_xml(info, declared.table, dany::fmu::model_guid(info));
    if (argc < 2) {
      std::cout << xml;
      return 0;
    }
    std::ifstream in(argv[1], std::ios::binary);
    std::ostringstream old;
    old << in.rdbuf();
    if (in && old.str() == xml) return 0;
    std::ofstream out(argv[1], std::ios::binary | std::ios::trunc);
    out << xml;
    if (!out) {
      std::cerr << "cannot write " << argv[1] << '\n';
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "modelDescription.xml generation failed: " << e.what() << '\n';
    return 1;
  }
}
