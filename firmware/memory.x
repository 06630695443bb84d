/* The budget, not the chip: both boards have more (STM32F405 1 MB / 128 KB, STM32F446RE 512 KB /
   128 KB), but the image is linked into 64 KB of flash and 16 KB of RAM, so a build that outgrows
   the budget of issue 13 fails to link. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 64K
  RAM : ORIGIN = 0x20000000, LENGTH = 16K
}
