#include "mesh/format_util.h"

#include <cerrno>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace octomesh::io {

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw InputError("'" + path + "': no such file (expected an existing mesh file)");
  }
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError("'" + path + "' is a folder, expected a mesh file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("'" + path + "': cannot open for reading (permission denied?)");
  std::string data;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError("'" + path + "': cannot read");
  data.resize(static_cast<size_t>(size));
  in.seekg(0, std::ios::beg);
  in.read(data.data(), size);
  if (!in) throw InputError("'" + path + "': read error");
  return data;
}

// ---- TextCursor ---------------------------------------------------------------------------

TextCursor::TextCursor(std::string path, std::string_view text, char comment,
                       std::string_view separators, size_t first_line)
    : path_(std::move(path)),
      text_(text),
      comment_(comment),
      separators_(separators),
      line_(first_line),
      token_line_(first_line) {}

bool TextCursor::is_blank(char c) const {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v' ||
         (!separators_.empty() && separators_.find(c) != std::string::npos);
}

bool TextCursor::skip_in_line() {
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == '\n') return false;
    if (comment_ != '\0' && c == comment_) {
      while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      return false;
    }
    if (!is_blank(c)) return true;
    ++pos_;
  }
  return false;
}

bool TextCursor::next_on_line(std::string_view& token) {
  if (!skip_in_line()) return false;
  const size_t start = pos_;
  while (pos_ < text_.size() && text_[pos_] != '\n' && !is_blank(text_[pos_]) &&
         !(comment_ != '\0' && text_[pos_] == comment_)) {
    ++pos_;
  }
  token = text_.substr(start, pos_ - start);
  token_line_ = line_;
  return true;
}

bool TextCursor::next(std::string_view& token) {
  while (pos_ < text_.size()) {
    if (next_on_line(token)) return true;
    if (pos_ < text_.size()) {  // at a '\n'
      ++pos_;
      ++line_;
    }
  }
  return false;
}

std::string_view TextCursor::rest_of_line() {
  size_t start = pos_;
  while (start < text_.size() && (text_[start] == ' ' || text_[start] == '\t')) ++start;
  size_t end = start;
  while (end < text_.size() && text_[end] != '\n') ++end;
  size_t stop = end;
  while (stop > start && is_blank(text_[stop - 1])) --stop;
  token_line_ = line_;
  pos_ = end;
  if (pos_ < text_.size()) {
    ++pos_;
    ++line_;
  }
  return text_.substr(start, stop - start);
}

bool TextCursor::next_line(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  size_t end = pos_;
  while (end < text_.size() && text_[end] != '\n') ++end;
  std::string_view l = text_.substr(pos_, end - pos_);
  if (comment_ != '\0') {
    const size_t c = l.find(comment_);
    if (c != std::string_view::npos) l = l.substr(0, c);
  }
  while (!l.empty() && (l.back() == '\r' || l.back() == ' ' || l.back() == '\t')) {
    l.remove_suffix(1);
  }
  token_line_ = line_;
  pos_ = end;
  if (pos_ < text_.size()) {
    ++pos_;
    ++line_;
  }
  line = l;
  return true;
}

std::string_view TextCursor::need(const char* what) {
  std::string_view token;
  if (!next(token)) {
    token_line_ = line_;
    fail(std::string("unexpected end of file, expected ") + what);
  }
  return token;
}

long long TextCursor::need_int(const char* what) { return to_int(need(what), what); }
double TextCursor::need_double(const char* what) { return to_double(need(what), what); }

long long TextCursor::need_int_on_line(const char* what) {
  std::string_view token;
  if (!next_on_line(token)) {
    token_line_ = line_;
    fail(std::string("line ends early, expected ") + what);
  }
  return to_int(token, what);
}

double TextCursor::need_double_on_line(const char* what) {
  std::string_view token;
  if (!next_on_line(token)) {
    token_line_ = line_;
    fail(std::string("line ends early, expected ") + what);
  }
  return to_double(token, what);
}

long long TextCursor::to_int(std::string_view token, const char* what) const {
  long long value = 0;
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, value);
  if (result.ec != std::errc() || result.ptr != end) {
    fail("'" + std::string(token) + "' is not an integer (expected " + what + ")");
  }
  return value;
}

double TextCursor::to_double(std::string_view token, const char* what) const {
  double value = 0;
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  auto result = std::from_chars(begin, end, value);
  if (result.ec == std::errc::result_out_of_range) {
    // Subnormal values parse as out of range; strtod gives the nearest double.
    value = std::strtod(std::string(token).c_str(), nullptr);
    result.ec = std::errc();
  }
  if (result.ec != std::errc() || result.ptr != end) {
    // Fortran-style exponents ("1.0D+02") appear in some Abaqus and Medit files.
    std::string fixed(token);
    for (char& c : fixed) {
      if (c == 'd' || c == 'D') c = 'e';
    }
    char* stop = nullptr;
    errno = 0;
    value = std::strtod(fixed.c_str(), &stop);
    if (fixed.empty() || stop != fixed.c_str() + fixed.size()) {
      fail("'" + std::string(token) + "' is not a number (expected " + what + ")");
    }
  }
  return value;
}

void TextCursor::fail(const std::string& what) const {
  throw InputError("'" + path_ + "' line " + std::to_string(token_line_) + ": " + what);
}

// ---- ByteCursor ---------------------------------------------------------------------------

void ByteCursor::require(size_t bytes, const char* what) const {
  if (pos_ > data_.size() || data_.size() - pos_ < bytes) {
    fail("truncated at byte " + std::to_string(pos_) + " of " + std::to_string(data_.size()) +
         ": expected " + what);
  }
}

void ByteCursor::seek(size_t pos, const char* what) {
  if (pos > data_.size()) {
    fail("truncated: " + std::string(what) + " at byte " + std::to_string(pos) +
         " is past the end of the file (" + std::to_string(data_.size()) + " bytes)");
  }
  pos_ = pos;
}

void ByteCursor::fail(const std::string& what) const {
  throw InputError("'" + path_ + "': " + what);
}

// ---- OutputFile ---------------------------------------------------------------------------

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  file_ = std::fopen(path_.c_str(), "wb");
  if (file_ == nullptr) {
    throw InputError("'" + path_ + "': cannot open for writing (" + std::strerror(errno) + ")");
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

OutputFile::~OutputFile() {
  if (file_ != nullptr) std::fclose(file_);
}

void OutputFile::write(const void* bytes, size_t size) {
  if (size == 0) return;
  if (file_ == nullptr || std::fwrite(bytes, 1, size, file_) != size) {
    throw InputError("'" + path_ + "': write failed after " + std::to_string(written_) +
                     " bytes (disk full?)");
  }
  written_ += size;
}

void OutputFile::close() {
  if (file_ == nullptr) return;
  const bool ok = std::fflush(file_) == 0 && !std::ferror(file_);
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw InputError("'" + path_ + "': write failed (disk full?)");
}

// ---- numbers ------------------------------------------------------------------------------

void append_double(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, result.ptr);
}

void append_int(std::string& out, long long value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, result.ptr);
}

bool host_is_little_endian() {
  const std::uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

void append_xyz(std::string& out, double x, double y, double z) {
  append_double(out, x);
  out += ' ';
  append_double(out, y);
  out += ' ';
  append_double(out, z);
}

void flush_when_full(std::string& out, OutputFile& file) {
  if (out.size() > (std::size_t{1} << 20)) {
    file.write(out);
    out.clear();
  }
}

}  // namespace octomesh::io
