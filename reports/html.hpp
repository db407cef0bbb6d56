// The report's index page: one self-contained HTML file (its style inline, no scripts, no
// fonts or files from elsewhere) that links only to files in its own folder.
#pragma once

#include <string>
#include <vector>

namespace reports {

std::string html_escape(const std::string& s);

class Page {
 public:
  explicit Page(const std::string& title);
  Page& heading(const std::string& text, int level = 2);
  Page& paragraph(const std::string& text);        // escaped
  Page& raw(const std::string& html);              // trusted markup
  // A table; cells are escaped. numeric_from: columns from this index are right-aligned.
  Page& table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows, std::size_t numeric_from = 1);
  // An image (the PNG) linking to its vector version, with a caption.
  Page& figure(const std::string& png, const std::string& svg, const std::string& caption);
  Page& links(const std::vector<std::pair<std::string, std::string>>& href_text);
  Page& pre(const std::string& text);
  std::string str() const;
  // Every href and src of the page, in order.
  const std::vector<std::string>& targets() const { return targets_; }

 private:
  std::string title_, body_;
  std::vector<std::string> targets_;
};

// The href and src values of an HTML text (for tests and checks).
std::vector<std::string> html_targets(const std::string& html);

}  // namespace reports
