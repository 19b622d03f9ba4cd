// Bytes through a framer, as the protocol suites push them.
#ifndef TEST_PROTOCOL_FRAMER_PUSH_H
#define TEST_PROTOCOL_FRAMER_PUSH_H

#include <string>
#include <vector>

#include "protocol.h"

struct pushed {
  proto_line_event event;
  std::string line;  // the line's bytes when READY
};

// Every line end the bytes brought, with the line when it is READY.
inline std::vector<pushed> push_bytes(proto_framer *framer, const std::string &bytes) {
  std::vector<pushed> out;
  for (char c : bytes) {
    proto_line_event event = proto_framer_push(framer, (uint8_t)c);
    if (event != PROTO_LINE_PENDING) {
      out.push_back({event, event == PROTO_LINE_READY ? std::string(framer->line, framer->length) : ""});
    }
  }
  return out;
}

inline std::vector<proto_line_event> events_of(const std::vector<pushed> &lines) {
  std::vector<proto_line_event> events;
  for (const pushed &p : lines) events.push_back(p.event);
  return events;
}

// Just the events of the line ends.
inline std::vector<proto_line_event> push_all(proto_framer *framer, const std::string &bytes) {
  return events_of(push_bytes(framer, bytes));
}

#endif
