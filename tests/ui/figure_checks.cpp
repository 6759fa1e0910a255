#include "tests/ui/figure_checks.h"

#include <QFile>
#include <QImage>
#include <QProcess>
#include <QStandardPaths>
#include <QXmlStreamReader>

#include <cmath>

namespace stun::testing {

double png_grey_stddev(const QString& path) {
  const QImage image(path);
  if (image.isNull()) return 0.0;
  const QImage grey = image.convertToFormat(QImage::Format_Grayscale8);
  double sum = 0, sq = 0;
  const double n = double(grey.width()) * grey.height();
  for (int y = 0; y < grey.height(); ++y) {
    const uchar* row = grey.constScanLine(y);
    for (int x = 0; x < grey.width(); ++x) {
      sum += row[x];
      sq += double(row[x]) * row[x];
    }
  }
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sq / n - mean * mean));
}

bool svg_parses(const QString& path, QStringList* texts, QString* error) {
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly)) {
    if (error) *error = "cannot open " + path;
    return false;
  }
  QXmlStreamReader xml(&f);
  bool root_seen = false;
  int text_depth = 0;
  while (!xml.atEnd()) {
    xml.readNext();
    if (xml.isStartElement()) {
      if (!root_seen) {
        root_seen = true;
        if (xml.name() != QLatin1String("svg")) {
          if (error) *error = "root element is " + xml.name().toString();
          return false;
        }
      }
      const auto n = xml.name();
      if (n == QLatin1String("text") || n == QLatin1String("tspan") ||
          n == QLatin1String("title") || n == QLatin1String("desc"))
        ++text_depth;
    } else if (xml.isEndElement()) {
      const auto n = xml.name();
      if (n == QLatin1String("text") || n == QLatin1String("tspan") ||
          n == QLatin1String("title") || n == QLatin1String("desc"))
        --text_depth;
    } else if (xml.isCharacters() && text_depth > 0 && texts) {
      const QString t = xml.text().toString().trimmed();
      if (!t.isEmpty()) texts->append(t);
    }
  }
  if (xml.hasError()) {
    if (error) *error = xml.errorString();
    return false;
  }
  return root_seen;
}

bool have_program(const QString& name) { return !QStandardPaths::findExecutable(name).isEmpty(); }

int pdfinfo(const QString& path, QString* output) {
  QProcess p;
  p.start("pdfinfo", {path});
  if (!p.waitForFinished(30000)) return -1;
  if (output) *output = QString::fromUtf8(p.readAllStandardOutput());
  return p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1;
}

}  // namespace stun::testing
