#include "i2c_bus.h"

I2cStatus i2c_bus_write_register(const I2cBus* bus, uint8_t address, uint8_t reg,
                                 uint8_t value) {
  const uint8_t bytes[2] = {reg, value};
  return bus->write(bus->context, address, bytes, 2);
}

I2cStatus i2c_bus_read_registers(const I2cBus* bus, uint8_t address, uint8_t first_reg,
                                 uint8_t* values, size_t count) {
  return bus->write_read(bus->context, address, &first_reg, 1, values, count);
}

const char* i2c_status_name(I2cStatus status) {
  switch (status) {
    case I2C_OK:
      return "ok";
    case I2C_NACK_ADDRESS:
      return "no ACK from the address";
    case I2C_NACK_DATA:
      return "data byte not acknowledged";
    case I2C_TIMEOUT:
      return "bus timeout";
    case I2C_BUS_ERROR:
      return "bus error";
  }
  return "unknown bus status";
}
