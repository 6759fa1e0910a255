#pragma once
// Checks on exported files shared by the chart and report tests: a PNG that
// is not blank, an SVG that parses as XML (and the text it draws), a PDF
// that pdfinfo opens.

#include <QString>
#include <QStringList>

namespace stun::testing {

// Standard deviation of the grey levels of the PNG (0 for a blank or
// unreadable image).
double png_grey_stddev(const QString& path);

// Whether the file parses as XML with an <svg> root; the text of every
// <text>/<tspan> (and title/desc) element is appended to `texts`.
bool svg_parses(const QString& path, QStringList* texts = nullptr, QString* error = nullptr);

// Whether pdfinfo is installed.
bool have_program(const QString& name);
// pdfinfo's exit code (0 = opened) and its output.
int pdfinfo(const QString& path, QString* output = nullptr);

}  // namespace stun::testing
