// A parser for the subset of IEC 61131-7 Fuzzy Control Language that docs/fuzzy.md documents:
// FUNCTION_BLOCK, VAR_INPUT, VAR_OUTPUT, FUZZIFY / DEFUZZIFY with point-list, TRIAN and (for
// COGS) singleton TERMs, METHOD (COG, COGS), DEFAULT, RANGE, and one RULEBLOCK with AND, OR,
// ACT, ACCU and rules with AND, OR, NOT and parentheses. Hand-written (recursive descent): no
// C++ FCL library is among the project's dependencies.
#pragma once

#include "dany/fuzzy_system.hpp"

#include <stdexcept>
#include <string>
#include <string_view>

namespace dany::fuzzy {

// A bad FCL file: what() is "<source>:<line>: <message>" ("<source>: <message>" for line 0),
// e.g. "mamdani.fcl:12: expected ';' after TERM, got 'END_FUZZIFY'".
class FclError : public std::runtime_error {
 public:
  FclError(const std::string& source, int line, const std::string& message);
  int line() const { return line_; }

 private:
  int line_;
};

// Parses and checks FCL text (every reference resolved, every value in range); throws FclError.
FuzzySystem parse_fcl(std::string_view text, const std::string& source);

// Reads and parses the file at path; `source` names it in the messages. An unreadable file is an
// FclError with line 0.
FuzzySystem load_fcl(const std::string& path, const std::string& source);

}  // namespace dany::fuzzy
