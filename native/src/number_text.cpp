#include "number_text.h"

#include <locale.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#if defined(__cpp_lib_to_chars) || (defined(_GLIBCXX_RELEASE) && _GLIBCXX_RELEASE >= 11)
#define FACESYNTH_FLOAT_CHARCONV 1
#endif

namespace facesynth::detail {
namespace {

// The "C" locale for this thread while in scope.
class CLocale {
 public:
  CLocale() : previous_(uselocale(c_locale())) {}
  ~CLocale() { uselocale(previous_); }
  CLocale(const CLocale&) = delete;
  CLocale& operator=(const CLocale&) = delete;

 private:
  static locale_t c_locale() {
    static const locale_t locale = newlocale(LC_ALL_MASK, "C", static_cast<locale_t>(0));
    return locale;
  }
  locale_t previous_;
};

}  // namespace

const char* parse_double_with_c_library(const char* begin, const char* end, double& value) {
  if (begin == end || !(std::isdigit(static_cast<unsigned char>(*begin)) || *begin == '-' || *begin == '.' ||
                        std::isalpha(static_cast<unsigned char>(*begin))))
    return nullptr;
  const std::string text(begin, end);  // strtod needs a terminated string
  const char* body = text.c_str() + (text[0] == '-' ? 1 : 0);
  if (body[0] == '0' && (body[1] == 'x' || body[1] == 'X')) {  // no hex: the "0" alone, as from_chars reads it
    value = body == text.c_str() ? 0.0 : -0.0;
    return begin + (body - text.c_str()) + 1;
  }
  CLocale c;
  char* stop = nullptr;
  errno = 0;
  const double parsed = std::strtod(text.c_str(), &stop);
  if (stop == text.c_str()) return nullptr;
  if (errno == ERANGE && (parsed == HUGE_VAL || parsed == -HUGE_VAL || parsed == 0.0)) return nullptr;
  value = parsed;
  return begin + (stop - text.c_str());
}

std::string shortest_text_with_c_library(double value) {
  CLocale c;
  char buffer[64];
  if (!std::isfinite(value)) {
    std::snprintf(buffer, sizeof buffer, "%g", value);  // inf, -inf, nan, as std::to_chars writes them
    return buffer;
  }
  if (value == 0.0) return std::signbit(value) ? "-0" : "0";
  int digits = 1;
  for (; digits < 17; ++digits) {
    std::snprintf(buffer, sizeof buffer, "%.*e", digits - 1, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  std::snprintf(buffer, sizeof buffer, "%.*e", digits - 1, value);
  std::string scientific = buffer;
  const int exponent = std::atoi(std::strchr(buffer, 'e') + 1);
  // The same digits in fixed notation: as many decimals as the last significant digit needs.
  std::snprintf(buffer, sizeof buffer, "%.*f", std::max(0, digits - 1 - exponent), value);
  std::string fixed = buffer;
  // %e writes trailing zeros of the mantissa when `digits` exceeds what is significant; to_chars does not.
  const auto mantissa_end = scientific.find('e');
  auto last = scientific.find_last_not_of('0', mantissa_end - 1);
  if (scientific[last] == '.') --last;
  scientific.erase(last + 1, mantissa_end - last - 1);
  return fixed.size() <= scientific.size() ? fixed : scientific;
}

const char* parse_double(const char* begin, const char* end, double& value) {
#ifdef FACESYNTH_FLOAT_CHARCONV
  const auto result = std::from_chars(begin, end, value);
  return result.ec == std::errc() ? result.ptr : nullptr;
#else
  return parse_double_with_c_library(begin, end, value);
#endif
}

std::string shortest_text(double value) {
#ifdef FACESYNTH_FLOAT_CHARCONV
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
#else
  return shortest_text_with_c_library(value);
#endif
}

}  // namespace facesynth::detail
