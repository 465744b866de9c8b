<!-- expect line 4 "_skipIf: column 5: unknown operator": a pre-condition script that does not parse -->
<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <NonProbeStep leg="{leg}" _skipIf="leg === 'FR'"/>
  </BehaviorTree>
</root>
