// dffd_io: MeshLab picked points, a minimal strict XML reader (dffd/io/pp.h).
#include "dffd/io/pp.h"

#include <cctype>

#include "text.h"

namespace dffd_io {

namespace {

using text::Cursor;
using text::Report;

bool xml_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

bool name_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == ':' ||
           static_cast<unsigned char>(c) >= 0x80;
}

bool read_name(Cursor& x, std::string& out) {
    const char* b = x.p;
    x.skip_while(name_char);
    out.assign(b, static_cast<size_t>(x.p - b));
    return !out.empty();
}

void put_utf8(std::string& out, uint32_t cp) {
    if (cp < 0x80) {
        out += static_cast<char>(cp);
    } else if (cp < 0x800) {
        out += static_cast<char>(0xC0 | (cp >> 6));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
        out += static_cast<char>(0xE0 | (cp >> 12));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
        out += static_cast<char>(0xF0 | (cp >> 18));
        out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    }
}

// Decodes the entities of an attribute value that starts at `line`.
bool decode(const std::string& raw, std::string& out, size_t line, const Report& report) {
    out.clear();
    for (size_t i = 0; i < raw.size(); ++i) {
        if (raw[i] != '&') {
            out += raw[i];
            continue;
        }
        const size_t semi = raw.find(';', i);
        if (semi == std::string::npos) return report.line(line, "'&' without ';' in an attribute value");
        const std::string ent = raw.substr(i + 1, semi - i - 1);
        if (ent == "lt") out += '<';
        else if (ent == "gt") out += '>';
        else if (ent == "amp") out += '&';
        else if (ent == "quot") out += '"';
        else if (ent == "apos") out += '\'';
        else if (ent.size() > 1 && ent[0] == '#') {
            uint32_t cp = 0;
            const bool hex = ent[1] == 'x' || ent[1] == 'X';
            const char* b = ent.data() + (hex ? 2 : 1);
            const char* e = ent.data() + ent.size();
            const auto r = std::from_chars(b, e, cp, hex ? 16 : 10);
            if (r.ec != std::errc() || r.ptr != e || b == e || cp == 0 || cp > 0x10FFFF ||
                (cp >= 0xD800 && cp <= 0xDFFF))
                return report.line(line, "bad character reference '&" + ent + ";'");
            put_utf8(out, cp);
        } else {
            return report.line(line, "unknown entity '&" + ent + ";'");
        }
        i = semi;
    }
    return true;
}

struct Attribute {
    std::string name, value;
};

// One attribute at the cursor (past the white space before it) of the tag <tag>.
bool attribute(Cursor& x, const std::string& tag, const Report& report, Attribute& a) {
    if (!read_name(x, a.name)) return report.line(x.line, "malformed attribute in <" + tag + ">");
    x.skip_while(xml_space);
    if (x.done() || *x.p != '=') return report.line(x.line, "attribute '" + a.name + "' of <" + tag + "> has no value");
    x.advance(1);
    x.skip_while(xml_space);
    if (x.done() || (*x.p != '"' && *x.p != '\''))
        return report.line(x.line, "attribute '" + a.name + "' value is not quoted");
    const char quote = *x.p;
    x.advance(1);
    const size_t vline = x.line;
    const char* vb = x.p;
    while (!x.done() && *x.p != quote) {
        if (*x.p == '<') return report.line(x.line, "'<' in the value of attribute '" + a.name + "'");
        x.advance(1);
    }
    if (x.done()) return report.line(vline, "unterminated value of attribute '" + a.name + "'");
    const std::string raw(vb, static_cast<size_t>(x.p - vb));
    x.advance(1);
    return decode(raw, a.value, vline, report);
}

bool point_from(const std::vector<Attribute>& attrs, size_t tag_line, const Report& report, PickedPoint& pt) {
    bool has[4] = {false, false, false, false};
    pt.active = true;
    pt.line = tag_line;
    for (const Attribute& a : attrs) {
        const int k = a.name == "x" ? 0 : a.name == "y" ? 1 : a.name == "z" ? 2 : -1;
        if (k >= 0) {
            const char* b = a.value.data();
            if (text::parse_real(b, b + a.value.size(), pt.xyz[k]) != text::Num::Ok)
                return report.line(tag_line, "point: " + a.name + "=\"" + a.value + "\" is not a finite number");
            has[k] = true;
        } else if (a.name == "name") {
            pt.name = a.value;
            has[3] = true;
        } else if (a.name == "active") {
            if (a.value == "1" || a.value == "true")
                pt.active = true;
            else if (a.value == "0" || a.value == "false")
                pt.active = false;
            else
                return report.line(tag_line, "point: active=\"" + a.value + "\" is not 0 or 1");
        }
    }
    static const char* kNames[4] = {"x", "y", "z", "name"};
    for (int k = 0; k < 4; ++k)
        if (!has[k]) return report.line(tag_line, std::string("point without a '") + kNames[k] + "' attribute");
    return true;
}

// What starts with "<!" or "<?": a comment, a processing instruction, CDATA or the DOCTYPE,
// skipped. `handled` false when it is none of these.
bool declaration(Cursor& x, bool in_root, bool after_root, const Report& report, bool& handled) {
    const size_t tag_line = x.line;
    handled = true;
    if (x.starts("<!--")) return x.skip_past("-->") || report.line(tag_line, "unterminated comment");
    if (x.starts("<?")) return x.skip_past("?>") || report.line(tag_line, "unterminated processing instruction");
    if (x.starts("<![CDATA[")) {
        if (!in_root) return report.line(x.line, "CDATA outside the root element");
        return x.skip_past("]]>") || report.line(tag_line, "unterminated CDATA section");
    }
    if (x.starts("<!DOCTYPE")) {
        if (after_root) return report.line(x.line, "DOCTYPE after the root element");
        const char* b = x.p;
        if (!x.skip_past(">")) return report.line(tag_line, "unterminated DOCTYPE");
        if (std::memchr(b, '[', static_cast<size_t>(x.p - b)))
            return report.line(tag_line, "DOCTYPE with an internal subset is not supported");
        return true;
    }
    handled = false;
    return true;
}

bool parse_impl(const char* data, size_t size, const Report& report, std::vector<PickedPoint>& out) {
    Cursor x{data + text::bom_size(data, size), data + size};
    std::vector<std::string> open;
    std::string root;
    bool root_closed = false;
    while (!x.done()) {
        if (*x.p != '<') {
            if (*x.p == '\0') return report.line(x.line, "unexpected NUL byte");
            if (open.empty() && !xml_space(*x.p))
                return report.line(x.line, "text outside the root element (not an XML picked-points file)");
            x.advance(1);
            continue;
        }
        const size_t tag_line = x.line;
        bool handled = false;
        if (!declaration(x, !open.empty(), !root.empty(), report, handled)) return false;
        if (handled) continue;
        if (x.starts("</")) {
            x.advance(2);
            std::string tag;
            if (!read_name(x, tag)) return report.line(x.line, "malformed end tag");
            x.skip_while(xml_space);
            if (x.done() || *x.p != '>') return report.line(x.line, "malformed end tag </" + tag + ">");
            x.advance(1);
            if (open.empty()) return report.line(x.line, "end tag </" + tag + "> without a start tag");
            if (open.back() != tag)
                return report.line(x.line, "end tag </" + tag + "> does not match <" + open.back() + ">");
            open.pop_back();
            if (open.empty()) root_closed = true;
            continue;
        }
        x.advance(1);
        std::string tag;
        if (!read_name(x, tag)) return report.line(x.line, "malformed tag");
        std::vector<Attribute> attrs;
        bool self_closing = false;
        for (;;) {
            const char* before = x.p;
            x.skip_while(xml_space);
            if (x.done()) return report.line(tag_line, "unterminated tag <" + tag + ">");
            if (*x.p == '>') {
                x.advance(1);
                break;
            }
            if (x.starts("/>")) {
                x.advance(2);
                self_closing = true;
                break;
            }
            if (*x.p == '<') return report.line(tag_line, "unterminated tag <" + tag + ">");
            if (x.p == before) return report.line(x.line, "missing space between attributes of <" + tag + ">");
            Attribute a;
            if (!attribute(x, tag, report, a)) return false;
            for (const Attribute& b : attrs)
                if (b.name == a.name)
                    return report.line(x.line, "attribute '" + a.name + "' repeated in <" + tag + ">");
            attrs.push_back(a);
        }
        if (open.empty()) {
            if (root_closed || !root.empty()) return report.line(tag_line, "a second root element <" + tag + ">");
            root = tag;
            if (root != "PickedPoints")
                return report.line(tag_line, "root element is <" + tag +
                                                 ">, not <PickedPoints> (not a MeshLab picked-points file)");
        }
        if (tag == "point" && !open.empty()) {
            PickedPoint pt;
            if (!point_from(attrs, tag_line, report, pt)) return false;
            out.push_back(pt);
        }
        if (!self_closing)
            open.push_back(tag);
        else if (open.empty())
            root_closed = true;
    }
    if (!open.empty()) return report.line(x.line, "file ends inside <" + open.back() + ">");
    if (root.empty()) return report.file("no <PickedPoints> element (not a MeshLab picked-points file)");
    return true;
}

}  // namespace

bool parse_pp(const char* data, size_t size, const std::string& name, std::vector<PickedPoint>& out,
              std::string& err) {
    return text::parse_with(parse_impl, data, size, name, out, err);
}

bool read_pp(const std::string& path, std::vector<PickedPoint>& out, std::string& err) {
    return text::read_with(parse_impl, path, out, err);
}

bool match_pp(const std::vector<PickedPoint>& a, const std::string& a_name, const std::vector<PickedPoint>& b,
              const std::string& b_name, std::vector<std::pair<size_t, size_t>>& pairs, std::string& err) {
    pairs.clear();
    auto where = [](const std::string& file, const PickedPoint& p) {
        return text::message(file, text::Where::line(p.line), "picked point '" + p.name + "' ");
    };
    // Names unique among each file's active points.
    for (int side = 0; side < 2; ++side) {
        const std::vector<PickedPoint>& v = side ? b : a;
        for (size_t i = 0; i < v.size(); ++i) {
            if (!v[i].active) continue;
            for (size_t j = 0; j < i; ++j)
                if (v[j].active && v[j].name == v[i].name) {
                    err = where(side ? b_name : a_name, v[i]) + "appears twice (first at line " +
                          text::num(v[j].line) + ")";
                    return false;
                }
        }
    }
    auto find = [](const std::vector<PickedPoint>& v, const std::string& name) {
        for (size_t j = 0; j < v.size(); ++j)
            if (v[j].active && v[j].name == name) return j;
        return v.size();
    };
    for (size_t i = 0; i < a.size(); ++i) {
        if (!a[i].active) continue;
        const size_t j = find(b, a[i].name);
        if (j == b.size()) {
            err = where(a_name, a[i]) + "has no active point of that name in " + b_name;
            pairs.clear();
            return false;
        }
        pairs.push_back({i, j});
    }
    for (const PickedPoint& q : b)
        if (q.active && find(a, q.name) == a.size()) {
            err = where(b_name, q) + "has no active point of that name in " + a_name;
            pairs.clear();
            return false;
        }
    return true;
}

}  // namespace dffd_io
