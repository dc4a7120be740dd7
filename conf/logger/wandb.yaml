backend: wandb
project: uavmec
mode: offline            # offline | online | disabled
