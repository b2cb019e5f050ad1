/* mbed LED1 on P1.18, active high. */
#ifndef MAGCAL_FIRMWARE_LED_H_
#define MAGCAL_FIRMWARE_LED_H_

void led_init(void);
void led_set(int on);

#endif /* MAGCAL_FIRMWARE_LED_H_ */
