/* QEMU mps2-an386 (ARM MPS2 FPGA image AN386, Cortex-M4F): ZBT SSRAM1 at 0x00000000 holds
 * the code and the vector table, ZBT SSRAM2/3 at 0x20000000 the data and the stack. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 256K
}
