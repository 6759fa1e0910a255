#pragma once
// Options described once. A request struct (TrainRequest, EmbedRequest)
// describes its settings to an OptionSink: each option's name, placeholder,
// help, allowed values and range, bound to the field that holds its default.
// The command line binds them to its parser (app/cli.h), the GUI's dialogs
// read their defaults, choices, ranges and tooltips from the same
// description (OptionDocs), so a setting is written down in one place.
// No parser, no Qt: every layer can include it.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace stun {

struct OptionDoc {
  std::string name;                  // without dashes: "max-steps"
  std::string placeholder;           // shown in help ("N", "DIR"); empty for a flag
  std::string help;                  // what it does; the default is shown from the field
  std::vector<std::string> choices;  // the values allowed (empty: any)
  std::optional<double> min, max;    // a number's allowed range, inclusive
  bool required = false;

  OptionDoc() = default;
  OptionDoc(std::string name_, std::string placeholder_, std::string help_,
            std::vector<std::string> choices_ = {})
      : name(std::move(name_)),
        placeholder(std::move(placeholder_)),
        help(std::move(help_)),
        choices(std::move(choices_)) {}
  OptionDoc& at_least(double v) {
    min = v;
    return *this;
  }
  OptionDoc& in_range(double lo, double hi) {
    min = lo;
    max = hi;
    return *this;
  }
  OptionDoc& must_be_given() {
    required = true;
    return *this;
  }
};

// Receives the options of a request, each bound to its field. A field's
// value when described is the option's default.
class OptionSink {
 public:
  OptionSink() = default;
  OptionSink(const OptionSink&) = default;
  OptionSink& operator=(const OptionSink&) = default;
  virtual ~OptionSink() = default;
  virtual void text(const OptionDoc& doc, std::string& field) = 0;
  virtual void path(const OptionDoc& doc, std::filesystem::path& field) = 0;
  virtual void integer(const OptionDoc& doc, int64_t& field) = 0;
  virtual void integer(const OptionDoc& doc, int& field) = 0;
  virtual void real(const OptionDoc& doc, double& field) = 0;
  virtual void flag(const OptionDoc& doc, bool& field) = 0;
  // Repeatable: every occurrence appends one value.
  virtual void texts(const OptionDoc& doc, std::vector<std::string>& field) = 0;
};

// An OptionSink that records what it is told: the GUI's dialogs look up an
// option's help, choices, range and default here.
class OptionDocs : public OptionSink {
 public:
  struct Entry {
    OptionDoc doc;
    std::string default_text;  // the field's value when described ("" for none)
  };
  void text(const OptionDoc& doc, std::string& field) override;
  void path(const OptionDoc& doc, std::filesystem::path& field) override;
  void integer(const OptionDoc& doc, int64_t& field) override;
  void integer(const OptionDoc& doc, int& field) override;
  void real(const OptionDoc& doc, double& field) override;
  void flag(const OptionDoc& doc, bool& field) override;
  void texts(const OptionDoc& doc, std::vector<std::string>& field) override;

  const std::vector<Entry>& entries() const { return entries_; }
  // The option called `name`; throws StunError when none was described
  // (a dialog asking for an option that does not exist is a defect).
  const Entry& at(const std::string& name) const;

 private:
  std::vector<Entry> entries_;
};

}  // namespace stun
