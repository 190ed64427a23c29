#pragma once
// A small strict XML reader for Qualisys .qca.txt files: elements, their
// attributes (with the five predefined entities) and their children; text,
// comments, the <?xml ...?> declaration and a DOCTYPE are skipped. A
// mismatched or unclosed tag is refused with its line.
#include <map>
#include <string>
#include <vector>

namespace scanimate::calibration::internal {

struct XmlElement {
  std::string name;
  std::map<std::string, std::string> attributes;
  std::vector<XmlElement> children;
  int line = 0;  // of the start tag
  // The children named `name`, in order.
  std::vector<const XmlElement*> Children(const std::string& name) const;
};

// The document's root element. Throws InputError "FILE:LINE: what".
XmlElement ParseXml(const std::string& text, const std::string& file);

}  // namespace scanimate::calibration::internal
