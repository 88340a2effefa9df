// Fast text for result rows: the shortest decimal that reads back to the same double
// (std::to_chars, like Python's repr) for each value, 0/1 and other whole-number columns as
// integers. Python's own float formatting costs about 0.5 us a value, which made writing the
// CSV the dominant cost of a run; this does the same job for a block of rows in one call.
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <system_error>

extern "C" {

// rows: nrows x ncols doubles, row-major. whole[c] != 0: print column c as an integer.
// Writes "v,v,...,v\n" per row into out (capacity cap). Returns the bytes written, or 0 if
// cap is too small (a caller sizing cap as nrows * ncols * 26 never sees that).
__attribute__((visibility("default"))) std::size_t dany_csv_rows(const double* rows, std::size_t nrows,
                                                                  std::size_t ncols, const std::uint8_t* whole,
                                                                  char* out, std::size_t cap) {
  char* p = out;
  char* const end = out + cap;
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      const double v = rows[r * ncols + c];
      std::to_chars_result res;
      if (whole[c]) {
        res = std::to_chars(p, end, static_cast<long long>(v));
      } else {
        res = std::to_chars(p, end, v);
      }
      if (res.ec != std::errc() || res.ptr == end) return 0;
      p = res.ptr;
      *p++ = c + 1 < ncols ? ',' : '\n';
    }
  }
  return static_cast<std::size_t>(p - out);
}

}  // extern "C"
