"""From RGB-D frames to what the user is told and shown: segmentation, scene analysis, guidance, speech, fusion."""
