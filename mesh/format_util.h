// Plumbing shared by the format readers and writers of mesh/: whole-file input, a text cursor with
// line numbers, a bounds-checked binary cursor, a checked output file and exact number formatting.
// Every failure is an InputError that names the file (and the line, for text formats).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>

#include "common/errors.h"

namespace octomesh::io {

/// Whole contents of `path`. Throws InputError "'<path>': cannot read (...)" for a missing or
/// unreadable file or a folder.
std::string read_file(const std::string& path);

/// Cursor over the text of a file. Tokens are separated by blanks (and by `separators`, if given).
/// Text from `comment` (when non-zero) to the end of the line is skipped.
class TextCursor {
 public:
  /// `first_line`: the line number of the first line of `text` (when it starts inside a file).
  TextCursor(std::string path, std::string_view text, char comment = '\0',
             std::string_view separators = "", size_t first_line = 1);

  /// Next token, on any line; false at the end of the file.
  bool next(std::string_view& token);
  /// Next token of the current line (the line of the last token); false when the line is done.
  bool next_on_line(std::string_view& token);
  /// The rest of the current line (trimmed of blanks); the cursor moves to the next line.
  std::string_view rest_of_line();
  /// Next line (without its end of line and comment); false at the end of the file.
  bool next_line(std::string_view& line);

  /// Next token or InputError "... unexpected end of file, expected <what>".
  std::string_view need(const char* what);
  /// Next token parsed as an integer / a real number, or InputError naming `what`.
  long long need_int(const char* what);
  double need_double(const char* what);
  /// The same, restricted to the current line.
  long long need_int_on_line(const char* what);
  double need_double_on_line(const char* what);

  long long to_int(std::string_view token, const char* what) const;
  double to_double(std::string_view token, const char* what) const;

  /// 1-based number of the line of the last token or line returned.
  size_t line() const { return token_line_; }
  const std::string& path() const { return path_; }
  /// Throws InputError "'<path>' line <N>: <what>".
  [[noreturn]] void fail(const std::string& what) const;

 private:
  bool is_blank(char c) const;
  /// Skips blanks and comments within the current line; returns false at its end.
  bool skip_in_line();

  std::string path_;
  std::string_view text_;
  char comment_;
  std::string separators_;
  size_t pos_ = 0;
  size_t line_ = 1;        // line of pos_
  size_t token_line_ = 1;  // line of the last token
};

/// Bounds-checked reader of binary data; multi-byte values are swapped when `swap` is set.
class ByteCursor {
 public:
  ByteCursor(std::string path, const std::string& data, bool swap = false)
      : path_(std::move(path)), data_(data), swap_(swap) {}

  template <typename T>
  T get(const char* what) {
    require(sizeof(T), what);
    T value;
    std::memcpy(&value, data_.data() + pos_, sizeof(T));
    if (swap_ && sizeof(T) > 1) {
      unsigned char* b = reinterpret_cast<unsigned char*>(&value);
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    pos_ += sizeof(T);
    return value;
  }
  /// Throws InputError "'<path>': truncated at byte <pos>: expected <what>" unless `bytes` remain.
  void require(size_t bytes, const char* what) const;
  void seek(size_t pos, const char* what);
  void skip(size_t bytes, const char* what) { seek(pos_ + bytes, what); }
  size_t pos() const { return pos_; }
  size_t size() const { return data_.size(); }
  bool at_end() const { return pos_ >= data_.size(); }
  void set_swap(bool swap) { swap_ = swap; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string path_;
  const std::string& data_;
  bool swap_;
  size_t pos_ = 0;
};

/// A file opened for writing, buffered; write errors become InputError naming the file.
class OutputFile {
 public:
  explicit OutputFile(std::string path);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  void write(const void* bytes, size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }
  template <typename T>
  void write_value(const T& value) {
    write(&value, sizeof(T));
  }
  /// Current size of what was written (bytes).
  std::uint64_t position() const { return written_; }
  /// Flushes and closes; throws InputError when the data could not be written (disk full...).
  void close();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t written_ = 0;
};

/// Appends the shortest decimal form of `value` that reads back to the same double (exact).
void append_double(std::string& out, double value);
void append_int(std::string& out, long long value);
/// Appends "x y z", each as append_double does (no newline).
void append_xyz(std::string& out, double x, double y, double z);

/// Writes `out` to `file` and empties it once it holds more than 1 MiB: the text writers build
/// their output in a string and hand it over in large pieces.
void flush_when_full(std::string& out, OutputFile& file);

/// True when the host stores multi-byte numbers little-endian (checked once).
bool host_is_little_endian();

}  // namespace octomesh::io
