<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="4" decider="fused" left_out="rig" fitted="fitted-daccd15e12.npz">
  <parameters>
    <parameter name="thesis_limit" value="0.5" unit="score"/>
    <parameter name="limit_margin" value="0.05" unit="score"/>
    <parameter name="lowest_limit" value="0.3" unit="score"/>
    <parameter name="background_quantile" value="0.9" unit="share"/>
    <parameter name="describe_s" value="2.0" unit="s"/>
    <parameter name="moving_lead" value="0.5" unit="share"/>
    <parameter name="still_share" value="0.4" unit="share"/>
    <parameter name="min_pause_s" value="0.5" unit="s"/>
    <parameter name="standing_speed" value="0.1" unit="leg lengths/s"/>
    <parameter name="min_segment_s" value="0.3" unit="s"/>
    <parameter name="gap_s" value="1.0" unit="s"/>
    <parameter name="whole_ratio" value="1.35" unit="ratio"/>
    <parameter name="merge_ratio" value="1.2" unit="ratio"/>
    <parameter name="best_coverage" value="0.4" unit="share"/>
    <parameter name="stepping_rate" value="0.5" unit="steps/s"/>
    <parameter name="fusion_weight" value="10.0" unit="weight"/>
    <parameter name="limit_factor" value="2.0" unit="ratio"/>
    <parameter name="limit_quantile" value="0.95" unit="share"/>
    <parameter name="background_margin" value="1.15" unit="ratio"/>
    <parameter name="sideways_share" value="0.25" unit="share"/>
    <parameter name="turning_rate" value="0.3" unit="rad/s"/>
    <parameter name="turning_angle" value="0.5" unit="rad"/>
    <parameter name="lateral_share" value="0.3" unit="share"/>
    <parameter name="tempo_factors" value="0.7 1.4" unit="times"/>
    <parameter name="min_lead" value="2" unit="samples"/>
    <parameter name="confidence_floor" value="0.01" unit="score"/>
    <parameter name="single_scale" value="0.35" unit="ratio"/>
  </parameters>
  <motion_class name="walk" cyclic="true" parts="legs" parts_by="samples" loo_right="6" loo_samples="6">
    <motion_object name="walk" length="17" path="walk-7abffc6b74.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true" parts="legs" parts_by="samples" loo_right="4" loo_samples="6">
    <motion_object name="run" length="12" path="run-e423716b1b.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false" parts="legs,torso,left_arm,right_arm" parts_by="samples" loo_right="5" loo_samples="6">
    <motion_object name="jump" length="22" path="jump-ed69b10d31.motion"/>
  </motion_class>
</learned_data>
