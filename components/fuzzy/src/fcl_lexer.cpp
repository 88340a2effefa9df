#include "fcl_lexer.hpp"

#include <cctype>
#include <charconv>

namespace dany::fuzzy::detail {

namespace {

bool is_digit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }
bool word_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0 || c == '_'; }
bool word_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_'; }

class Lexer {
 public:
  Lexer(std::string_view text, const std::string& source) : s_(text), source_(source) {}

  std::vector<Token> run() {
    std::vector<Token> tokens;
    for (;;) {
      skip_space_and_comments();
      if (i_ >= s_.size()) break;
      tokens.push_back(next());
    }
    // The end of file is reported at the last token's line, not on a trailing empty line.
    tokens.push_back({Token::End, "end of file", tokens.empty() ? line_ : tokens.back().line, 0});
    return tokens;
  }

 private:
  char at(std::size_t k) const { return k < s_.size() ? s_[k] : '\0'; }

  void skip_space_and_comments() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n') {
        ++line_;
        ++i_;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++i_;
      } else if (c == '/' && at(i_ + 1) == '/') {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
      } else if ((c == '(' && at(i_ + 1) == '*') || (c == '/' && at(i_ + 1) == '*')) {
        const char close = c == '(' ? ')' : '/';
        const int start = line_;
        i_ += 2;
        while (!(at(i_) == '*' && at(i_ + 1) == close)) {
          if (i_ >= s_.size()) throw FclError(source_, start, std::string("unterminated comment ") + c + "*");
          if (s_[i_] == '\n') ++line_;
          ++i_;
        }
        i_ += 2;
      } else {
        return;
      }
    }
  }

  // A number: [+-] digits [. digits] [e [+-] digits], or [+-] . digits; "1..2" is 1, "..", 2.
  bool number_at(std::size_t k) const {
    if (at(k) == '+' || at(k) == '-') ++k;
    return is_digit(at(k)) || (at(k) == '.' && is_digit(at(k + 1)));
  }

  Token next() {
    const std::size_t begin = i_;
    const char c = s_[i_];
    if (word_start(c)) {
      while (word_char(at(i_))) ++i_;
      return {Token::Word, std::string(s_.substr(begin, i_ - begin)), line_, 0};
    }
    if (number_at(i_)) return number();
    if ((c == ':' && at(i_ + 1) == '=') || (c == '.' && at(i_ + 1) == '.')) {
      i_ += 2;
      return {Token::Punct, std::string(s_.substr(begin, 2)), line_, 0};
    }
    if (c == ':' || c == ';' || c == '(' || c == ')' || c == ',') {
      ++i_;
      return {Token::Punct, std::string(1, c), line_, 0};
    }
    throw FclError(source_, line_, std::string("unexpected character '") + c + "'");
  }

  Token number() {
    const std::size_t begin = i_;
    if (at(i_) == '+' || at(i_) == '-') ++i_;
    while (is_digit(at(i_))) ++i_;
    if (at(i_) == '.' && at(i_ + 1) != '.') {
      ++i_;
      while (is_digit(at(i_))) ++i_;
    }
    if (at(i_) == 'e' || at(i_) == 'E') {
      std::size_t k = i_ + 1;
      if (at(k) == '+' || at(k) == '-') ++k;
      if (is_digit(at(k))) {
        i_ = k;
        while (is_digit(at(i_))) ++i_;
      }
    }
    const std::string text(s_.substr(begin, i_ - begin));
    const char* first = text.c_str() + (text[0] == '+' ? 1 : 0);  // from_chars takes no '+'
    double value = 0;
    const auto [end, error] = std::from_chars(first, text.c_str() + text.size(), value);
    if (error != std::errc() || end != text.c_str() + text.size()) {
      throw FclError(source_, line_, "invalid number '" + text + "'");
    }
    if (word_char(at(i_))) {
      throw FclError(source_, line_, "invalid number '" + text + at(i_) + "...'");
    }
    return {Token::Number, text, line_, value};
  }

  std::string_view s_;
  const std::string& source_;
  std::size_t i_ = 0;
  int line_ = 1;
};

}  // namespace

std::vector<Token> tokenize(std::string_view text, const std::string& source) { return Lexer(text, source).run(); }

}  // namespace dany::fuzzy::detail
