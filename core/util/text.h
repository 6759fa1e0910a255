#pragma once
// Strings that come from files or from the command line (method, dataset,
// split, image, attribute and file names, sidecar entries) are shown, never
// obeyed. A run file whose method name holds ESC must not clear the screen,
// retitle the terminal, forge an output line, break a CSV row, a Markdown or
// LaTeX table, an HTML page or an SVG figure (XML has no control
// characters). Every such string passes through shown() before any other
// escaping; the format functions below do both.
//
// shown() escapes, and passes every other character through:
//   - C0 controls U+0000..U+001F and DEL U+007F: \n, \r, \t as such, the
//     others as \xHH ("\x1b");
//   - C1 controls U+0080..U+009F (a terminal obeys them too) and the
//     characters that reorder or break text without being seen: the
//     bidirectional marks, embeddings, overrides and isolates (U+061C,
//     U+200E, U+200F, U+202A..U+202E, U+2066..U+2069), the line and
//     paragraph separators (U+2028, U+2029) and the byte order mark U+FEFF,
//     as \u{HHHH};
//   - every byte that is not part of well-formed UTF-8 (a truncated, overlong
//     or surrogate sequence), as \xHH.

#include <string>
#include <string_view>

namespace stun {

enum class Newlines {
  Escape,  // a name: one line, always
  Keep,    // a message of several lines the program composed ('\n' kept)
};

// The string with the characters above escaped; the identity on printable
// text. `keep` applies to '\n' only.
std::string shown(std::string_view s, Newlines keep = Newlines::Escape);

// Whether shown() would change the string.
bool needs_escaping(std::string_view s);

// A CSV field (RFC 4180): shown(), then quoted when it holds a comma, a quote,
// or starts or ends with a space.
std::string csv_field(std::string_view s);

// Text for a Markdown table cell or paragraph: shown(), then the characters
// Markdown would read as markup in a table cell or a paragraph (\ ` * _ [ ]
// < > | ~ & anywhere, # + - at the start) backslash-escaped.
std::string markdown_text(std::string_view s);

// Text for LaTeX: shown(), then \ { } $ & # ^ _ % ~ written as commands that
// print them.
std::string latex_text(std::string_view s);

// Text for HTML and XML element content or a quoted attribute: shown(), then
// & < > " ' as entities.
std::string html_text(std::string_view s);

// JSON text (nlohmann's dump) with the characters shown() escapes that JSON
// itself leaves raw (DEL, C1, the bidirectional and separator characters) as
// \uXXXX: the same string to a JSON reader, inert in a terminal. Such
// characters only occur inside JSON strings, so the result is valid JSON.
std::string json_escape_invisible(std::string_view json);

}  // namespace stun
