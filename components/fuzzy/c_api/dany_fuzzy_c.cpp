#include "dany_fuzzy_c.h"

#include "dany/fcl.hpp"
#include "dany/fuzzy_engine.hpp"
#include "dany/fuzzy_pd.hpp"

#include <algorithm>
#include <cstring>
#include <exception>
#include <string>

struct dany_fuzzy {
  dany::fuzzy::Engine engine;
};

namespace {

void copy_message(const std::string& message, char* error, size_t error_len) {
  if (!error || error_len == 0) return;
  const size_t n = std::min(message.size(), error_len - 1);
  std::memcpy(error, message.data(), n);
  error[n] = '\0';
}

template <class Make>
dany_fuzzy* make(Make&& system, char* error, size_t error_len) {
  try {
    return new dany_fuzzy{dany::fuzzy::Engine(system())};
  } catch (const std::exception& e) {
    copy_message(e.what(), error, error_len);
  } catch (...) {
    copy_message("unknown error", error, error_len);
  }
  return nullptr;
}

}  // namespace

extern "C" {

dany_fuzzy* dany_fuzzy_parse(const char* text, const char* source, char* error, size_t error_len) {
  if (!text || !source) return nullptr;
  return make([&] { return dany::fuzzy::parse_fcl(text, source); }, error, error_len);
}

dany_fuzzy* dany_fuzzy_load(const char* path, const char* source, char* error, size_t error_len) {
  if (!path || !source) return nullptr;
  return make([&] { return dany::fuzzy::load_fcl(path, source); }, error, error_len);
}

void dany_fuzzy_free(dany_fuzzy* h) { delete h; }

int dany_fuzzy_input_count(const dany_fuzzy* h) { return h ? h->engine.input_count() : DANY_FUZZY_E_NULL; }
int dany_fuzzy_output_count(const dany_fuzzy* h) { return h ? h->engine.output_count() : DANY_FUZZY_E_NULL; }

int dany_fuzzy_evaluate(dany_fuzzy* h, size_t n, const double* inputs, double* outputs, int resolution) {
  if (!h || (n > 0 && (!inputs || !outputs))) return DANY_FUZZY_E_NULL;
  if (resolution < 0) return DANY_FUZZY_E_ARGUMENT;
  const size_t ni = static_cast<size_t>(h->engine.input_count()), no = static_cast<size_t>(h->engine.output_count());
  try {
    for (size_t k = 0; k < n; ++k) h->engine.evaluate(inputs + k * ni, outputs + k * no, resolution);
  } catch (...) {
    return DANY_FUZZY_E_INTERNAL;
  }
  return DANY_FUZZY_OK;
}

int dany_fuzzy_check_controller(const dany_fuzzy* h, char* error, size_t error_len) {
  if (!h) return DANY_FUZZY_E_NULL;
  try {
    dany::fuzzy::check_controller_variables(h->engine.system());
  } catch (const std::exception& e) {
    copy_message(e.what(), error, error_len);
    return DANY_FUZZY_E_ARGUMENT;
  }
  copy_message("", error, error_len);
  return DANY_FUZZY_OK;
}

}  // extern "C"
