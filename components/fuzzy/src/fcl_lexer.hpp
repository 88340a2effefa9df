// Tokens of FCL: words (keywords and identifiers), numbers and punctuation, with their lines.
// Comments (* ... *), /* ... */ and // ... are skipped.
#pragma once

#include "dany/fcl.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace dany::fuzzy::detail {

struct Token {
  enum Kind { Word, Number, Punct, End } kind = End;
  std::string text;  // as written; "end of file" for End
  int line = 0;
  double number = 0;  // Number only
};

// Throws FclError for a character that starts no token or an unterminated comment.
std::vector<Token> tokenize(std::string_view text, const std::string& source);

}  // namespace dany::fuzzy::detail
