#pragma once
// Export of a figure from its one drawing code: PNG (chosen DPI, size from
// the figure's paper size or a given one), SVG (QtSvg) and PDF (vector,
// QPdfWriter, fonts embedded). Works under the offscreen platform and with
// no display. Every file is written atomically.

#include <QImage>
#include <QSizeF>

#include <filesystem>

namespace stun::ui {

class Figure;

// Lays `figure` out at `paper_size` points (its own when empty), in its
// scene or in a temporary one. Called by every export below.
void lay_out(Figure& figure, QSizeF paper_size = {});

// The figure as an image of paper size * dpi / 72 pixels, DPI in metadata.
QImage render_image(Figure& figure, double dpi = 200.0, QSizeF paper_size = {});

void export_png(Figure& figure, const std::filesystem::path& path, double dpi = 200.0,
                QSizeF paper_size = {});
// An image as PNG, encoded in memory and written atomically; throws StunError
// naming the file when it cannot be.
void save_png(const QImage& image, const std::filesystem::path& path);
void export_svg(Figure& figure, const std::filesystem::path& path, QSizeF paper_size = {});
void export_pdf(Figure& figure, const std::filesystem::path& path, QSizeF paper_size = {});

}  // namespace stun::ui
