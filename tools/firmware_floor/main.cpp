// The firmware's platform floor, for tools/size-cuts: what the parts the Uno firmware
// cannot do without cost in flash with no HuePick logic at all. Arduino's Serial,
// Wire (with its timeout), EEPROM, micros() and delayMicroseconds(), one jsmn parse, and
// the float routines and libm functions the IK calls. The volatile sinks keep the
// compiler from dropping any of them. Not a firmware: it does nothing useful.
#include <Arduino.h>
#include <EEPROM.h>
#include <Wire.h>
#include <jsmn.h>
#include <math.h>

static volatile float float_sink;
static volatile uint8_t byte_sink;

void setup() {
  Serial.begin(115200);
  Wire.begin();
  Wire.setClock(400000UL);
  Wire.setWireTimeout(5000UL, true);
}

void loop() {
  static char line[97];
  static uint8_t length;
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c != '\n' && length < sizeof(line) - 1) {
      line[length++] = c;
      continue;
    }
    jsmn_parser parser;
    jsmntok_t tokens[30];
    jsmn_init(&parser);
    byte_sink = (uint8_t)jsmn_parse(&parser, line, length, tokens, 30);
    length = 0;
    Serial.write('{');
  }
  float a = float_sink, b = float_sink;
  float_sink = atan2f(a, b) + sqrtf(a) * sinf(a) / cosf(b) - a;
  uint16_t counts = (uint16_t)(float_sink * 4.0f);
  uint8_t bytes[5] = {6, 0, 0, (uint8_t)counts, (uint8_t)(counts >> 8)};
  Wire.beginTransmission(0x40);
  Wire.write(bytes, sizeof(bytes));
  byte_sink = Wire.endTransmission();
  EEPROM.update(0, byte_sink);
  float_sink += (float)(int32_t)micros();
  delayMicroseconds(10);
}
