"""What several learners share: demonstrations as tensors, masking, the recurrent core, checks."""
