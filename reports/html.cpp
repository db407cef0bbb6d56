#include "reports/html.hpp"

namespace reports {

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

Page::Page(const std::string& title) : title_(title) {}

Page& Page::heading(const std::string& text, int level) {
  const std::string l = std::to_string(level);
  body_ += "<h" + l + ">" + html_escape(text) + "</h" + l + ">\n";
  return *this;
}

Page& Page::paragraph(const std::string& text) {
  body_ += "<p>" + html_escape(text) + "</p>\n";
  return *this;
}

Page& Page::raw(const std::string& html) {
  body_ += html;
  return *this;
}

Page& Page::table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows, std::size_t numeric_from) {
  body_ += "<table>\n<tr>";
  for (const std::string& h : header) body_ += "<th>" + html_escape(h) + "</th>";
  body_ += "</tr>\n";
  for (const auto& r : rows) {
    body_ += "<tr>";
    for (std::size_t k = 0; k < r.size(); ++k) body_ += std::string(k >= numeric_from ? "<td class=\"n\">" : "<td>") + html_escape(r[k]) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</table>\n";
  return *this;
}

Page& Page::figure(const std::string& png, const std::string& svg, const std::string& caption) {
  body_ += "<figure><a href=\"" + html_escape(svg) + "\"><img src=\"" + html_escape(png) + "\" alt=\"" + html_escape(caption) +
           "\"></a><figcaption>" + html_escape(caption) + " <a href=\"" + html_escape(svg) + "\">SVG</a></figcaption></figure>\n";
  targets_.push_back(svg), targets_.push_back(png), targets_.push_back(svg);
  return *this;
}

Page& Page::links(const std::vector<std::pair<std::string, std::string>>& href_text) {
  body_ += "<ul class=\"files\">\n";
  for (const auto& [href, text] : href_text) {
    body_ += "<li><a href=\"" + html_escape(href) + "\">" + html_escape(text) + "</a></li>\n";
    targets_.push_back(href);
  }
  body_ += "</ul>\n";
  return *this;
}

Page& Page::pre(const std::string& text) {
  body_ += "<pre>" + html_escape(text) + "</pre>\n";
  return *this;
}

std::string Page::str() const {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + html_escape(title_) +
         "</title>\n<style>\n"
         "body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\n"
         "table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #ccc;padding:0.25em 0.6em}\n"
         "th{background:#f2f2f2;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums}\n"
         "figure{margin:1.5em 0}img{max-width:100%;border:1px solid #ddd}figcaption{color:#555;font-size:0.92em}\n"
         "pre{background:#f7f7f7;padding:0.8em;overflow-x:auto;font-size:0.85em}.warn{color:#a40000}\n"
         "</style>\n</head>\n<body>\n<h1>" +
         html_escape(title_) + "</h1>\n" + body_ + "</body>\n</html>\n";
}

std::vector<std::string> html_targets(const std::string& html) {
  std::vector<std::string> out;
  for (const char* attr : {"href=\"", "src=\""}) {
    const std::string a = attr;
    for (std::size_t at = html.find(a); at != std::string::npos; at = html.find(a, at + 1)) {
      const std::size_t start = at + a.size(), end = html.find('"', start);
      if (end == std::string::npos) break;
      std::string v = html.substr(start, end - start);
      std::string plain;  // &amp; back to &
      for (std::size_t k = 0; k < v.size(); ++k) {
        plain += v[k];
        if (v.compare(k, 5, "&amp;") == 0) k += 4;
      }
      out.push_back(plain);
    }
  }
  return out;
}

}  // namespace reports
