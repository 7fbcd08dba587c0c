# Run: clipft collect datasets/metaworld-6task.yaml && clipft train recipes/multitask.yaml   (needs the openai ViT-B-32 weights: Hub access, or --model.pretrained=/path/to/open_clip_pytorch_model.bin)
# The paper's setup: ViT-B/32 pretrained by OpenAI, one model for the six MetaWorld tasks, 1e5 images.
# OpenAI's weights were trained with QuickGELU: open_clip's ViT-B-32-quickgelu is their architecture (ViT-B-32
# builds GELU). Without Hub access, pass the file open_clip downloads for the tag (open_clip_pytorch_model.bin
# of timm/vit_base_patch32_clip_224.openai) as --model.pretrained; tests/test_vit_b32.py runs this recipe so.
# On a GPU, --mixed_precision=bf16 (accelerate's autocast; the device is accelerate's).
output: outputs/runs/vit-b-32-multitask
model:
  architecture: ViT-B-32-quickgelu
  pretrained: openai
data:
  datasets:
  - outputs/datasets/metaworld-6task/drawer-close
  - outputs/datasets/metaworld-6task/drawer-open
  - outputs/datasets/metaworld-6task/door-close
  - outputs/datasets/metaworld-6task/door-open
  - outputs/datasets/metaworld-6task/window-close
  - outputs/datasets/metaworld-6task/window-open
  validation_fraction: 0.1
  validation_pairs: 2000
steps: 5000
pairs_per_step: 64
learning_rate: 0.00001
weight_decay: 0.1
warmup_steps: 200
eval_every: 500
checkpoint_every: 500
mixed_precision: "no"
seed: 0
