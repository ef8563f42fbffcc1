// Arduino entry point of the spinrig firmware.
#include <Arduino.h>

void setup() {
  Serial.begin(115200);
  Serial.println(F("# spinrig firmware booting"));
}

void loop() {}
