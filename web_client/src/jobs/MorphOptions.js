// How the next morph interpolates, chosen under Morph before Run (job fields `interpolation`,
// `pose_scale`, `keyframes` of POST /api/v1/jobs), and what a finished job's stats `quality` say
// about it (the quality line, and a warning when the shape collapses or triangles flip).
// Emits 'change' ( { interpolation, poseScale } ) when the person picks another choice.

import { Emitter } from '../app/Emitter.js';
import { $ } from '../app/dom.js';

export const INTERPOLATIONS = {
	linear: {
		label: 'linear',
		name: 'linear',
		short: 'Straight paths plus your tangents; fast.',
		tip: 'Linear: every point moves on a straight line from A to B, bent by the tangents you drag (the green handles). Fast; the shape can flatten half way when A and B face different ways.',
	},
	rigid: {
		label: 'rigid',
		name: 'rigid',
		short: 'Turns the pose of the feature points; for meshes facing different ways.',
		tip: 'Rigid: the pose between the feature points is rotated (and moved) from A to B, every point follows in that moving frame. Good when the meshes face different ways.',
	},
	arap: {
		label: 'as-rigid-as-possible',
		name: 'as-rigid-as-possible',
		short: 'Each triangle turns as rigidly as possible; keeps the volume; slower.',
		tip: 'As-rigid-as-possible: each triangle rotates and stretches as rigidly as possible from A to B. Keeps the volume and the shape half way; slower.',
	},
};

/**
 * What the page picks before the person does (the choice is kept in the session after): the
 * server's default (README, "why linear stays the default": rigid and arap turn over more sliver
 * triangles on nets that do not turn around, and arap costs a factorization and K key shapes).
 * A run that collapses says to try rigid or arap (qualityAdvice).
 */
export const DEFAULT_INTERPOLATION = 'linear';

export const POSE_SCALE_TIP = 'Rigid and as-rigid-as-possible: also fit a uniform scale from A\'s feature points to B\'s (for meshes of different sizes); without it the pose only rotates and moves.';

/** A valid choice from anything stored: { interpolation, poseScale, keyframes? }. */
export function normalizeMorphOptions( o ) {

	const out = { interpolation: DEFAULT_INTERPOLATION, poseScale: false };
	if ( ! o || typeof o !== 'object' ) return out;
	if ( Object.prototype.hasOwnProperty.call( INTERPOLATIONS, o.interpolation ) ) out.interpolation = o.interpolation;
	if ( typeof o.poseScale === 'boolean' ) out.poseScale = o.poseScale;
	if ( Number.isInteger( o.keyframes ) && o.keyframes >= 2 && o.keyframes <= 1000 ) out.keyframes = o.keyframes;
	return out;

}

/**
 * The job request's fields for a choice: `interpolation` always (the server's default may change:
 * the page sends what the person chose), `pose_scale` for rigid and arap, `keyframes` for arap
 * when one was set (the server has a default).
 */
export function jobRequestFields( options ) {

	const o = normalizeMorphOptions( options );
	const out = { interpolation: o.interpolation };
	if ( o.interpolation !== 'linear' ) out.pose_scale = o.poseScale;
	if ( o.interpolation === 'arap' && o.keyframes !== undefined ) out.keyframes = o.keyframes;
	return out;

}

// ---- quality ------------------------------------------------------------------------------

/** A job's stats.quality, or null when it has none (an older server, a job of another kind). */
export function jobQuality( job ) {

	const q = job && job.stats && job.stats.quality;
	return q && typeof q === 'object' && Number.isFinite( q.volume_ratio_min ) ? q : null;

}

/** The interpolation a job used: its stats.interpolation.mode, else what was asked, else null. */
export function jobInterpolation( job, asked = null ) {

	const s = job && job.stats && job.stats.interpolation;
	if ( s && typeof s.mode === 'string' ) return s.mode;
	if ( job && typeof job.interpolation === 'string' ) return job.interpolation;
	return asked;

}

const plural = ( n, one, many ) => n + ' ' + ( n === 1 ? one : many );

/** A share of the surface as a short percentage: "0.04%", "2.3%", "< 0.01%". */
function percentOfArea( share ) {

	const p = 100 * share;
	if ( p > 0 && p < 0.01 ) return '< 0.01%';
	return ( p < 1 ? p.toFixed( 2 ) : p < 10 ? p.toFixed( 1 ) : p.toFixed( 0 ) ) + '%';

}

/** "volume kept ≥ 83% · 0 flipped triangles" from stats.quality (null without it). */
export function qualityLine( quality ) {

	if ( ! quality ) return null;
	const kept = Math.max( 0, Math.min( 100, Math.floor( 100 * quality.volume_ratio_min + 1e-9 ) ) );
	const flipped = Number.isFinite( quality.flipped_faces_max ) ? quality.flipped_faces_max : 0;
	const area = flipped > 0 && Number.isFinite( quality.flipped_area_max ) ? ' (' + percentOfArea( quality.flipped_area_max ) + ' of the area)' : '';
	return 'volume kept ≥ ' + kept + '% · ' + plural( flipped, 'flipped triangle', 'flipped triangles' ) + area;

}

/** The quality line's tooltip: what was measured, and where. */
export function qualityTitle( quality, mode ) {

	if ( ! quality ) return '';
	const t = ( x ) => ( Number.isFinite( x ) ? ' (lowest at t = ' + x.toFixed( 2 ) + ')' : '' );
	const name = mode && INTERPOLATIONS[ mode ] ? INTERPOLATIONS[ mode ].name : mode;
	return ( name ? 'Interpolation: ' + name + '. ' : '' ) + 'Measured at ' + ( quality.samples || 'several' ) + ' times along the morph: the enclosed volume against the straight blend of A\'s and B\'s volumes' + t( quality.volume_ratio_min_t ) +
		', and the triangles that turn over against their orientation at t = 0 and t = 1' + ( quality.flipped_faces_max > 0 && Number.isFinite( quality.flipped_faces_max_t ) ? ' (most at t = ' + quality.flipped_faces_max_t.toFixed( 2 ) + ')' : '' ) + '.';

}

/**
 * A warning when the morph loses its shape (volume_ratio_min < 0.5) or turns triangles over
 * (flipped_faces_max > 0), saying what to try next for the interpolation `mode` it used; else null.
 */
export function qualityAdvice( quality, mode ) {

	if ( ! quality ) return null;
	const collapsed = quality.volume_ratio_min < 0.5;
	const flipped = quality.flipped_faces_max > 0;
	if ( ! collapsed && ! flipped ) return null;
	const at = ( x ) => ( Number.isFinite( x ) ? ' at t = ' + x.toFixed( 2 ) : '' );
	const what = [];
	if ( collapsed ) what.push( 'keeps only ' + Math.max( 0, Math.floor( 100 * quality.volume_ratio_min ) ) + '% of its volume' + at( quality.volume_ratio_min_t ) );
	if ( flipped ) what.push( 'turns ' + plural( quality.flipped_faces_max, 'triangle', 'triangles' ) + ' over' + at( quality.flipped_faces_max_t ) + ( Number.isFinite( quality.flipped_area_max ) ? ' (' + percentOfArea( quality.flipped_area_max ) + ' of the area)' : '' ) );
	let next;
	if ( collapsed ) {

		if ( mode === 'linear' || ! mode ) next = 'Try rigid (when the meshes face different ways) or as-rigid-as-possible under Morph, then Run again.';
		else if ( mode === 'rigid' ) next = 'Try as-rigid-as-possible under Morph, then Run again.';
		else next = 'More feature pairs where the shapes differ most (Suggest pairs) usually help; then Run again.';

	} else {

		// Only flips: mostly thin slivers of the overlay when their area is small, and rigid or arap
		// do not always turn fewer over (README, the arap table).
		const slivers = Number.isFinite( quality.flipped_area_max ) && quality.flipped_area_max < 0.02 ? 'Small flips are mostly thin slivers of the merged mesh. ' : '';
		if ( mode === 'linear' || ! mode ) next = slivers + 'When the meshes face different ways, try rigid or as-rigid-as-possible under Morph; feature pairs at corresponding places (Suggest pairs) help every mode.';
		else next = slivers + 'Feature pairs at corresponding places (Suggest pairs) usually help' + ( mode === 'rigid' ? '; as-rigid-as-possible is another try' : '' ) + '.';

	}

	return 'The morph ' + what.join( ' and ' ) + '. ' + next;

}

// ---- the controls -------------------------------------------------------------------------

export class MorphOptions extends Emitter {

	constructor( initial = null ) {

		super();
		this.value = normalizeMorphOptions( initial );

	}

	/** The job request's fields for the current choice. */
	requestFields() {

		return jobRequestFields( this.value );

	}

	/** Sets the choice (a partial { interpolation, poseScale, keyframes }), shows it; emits 'change'. */
	set( patch, { silent = false } = {} ) {

		this.value = normalizeMorphOptions( { ...this.value, ...patch } );
		this.render();
		if ( ! silent ) this.emit( 'change', { ...this.value } );
		return this;

	}

	/** Shows the choice in the controls: the radio, the checkbox (off for linear), the note (short; the tip on hover). */
	render() {

		const { interpolation, poseScale } = this.value;
		const box = $( 'interpolation' );
		const radio = box.querySelector( 'input[value="' + interpolation + '"]' );
		if ( radio ) radio.checked = true;
		const scale = $( 'pose-scale' );
		scale.checked = poseScale;
		scale.disabled = interpolation === 'linear';
		const note = $( 'interpolation-note' );
		note.textContent = INTERPOLATIONS[ interpolation ].short;
		note.title = INTERPOLATIONS[ interpolation ].tip;
		return this;

	}

	/** Listens to the radios and the checkbox; writes the tooltips from INTERPOLATIONS. */
	bindControls() {

		for ( const [ value, info ] of Object.entries( INTERPOLATIONS ) ) {

			const input = $( 'interpolation' ).querySelector( 'input[value="' + value + '"]' );
			if ( input.parentElement ) input.parentElement.title = info.tip;
			input.addEventListener( 'change', () => this.set( { interpolation: value } ) );

		}

		const scale = $( 'pose-scale' );
		if ( scale.parentElement ) scale.parentElement.title = POSE_SCALE_TIP;
		scale.addEventListener( 'change', () => this.set( { poseScale: scale.checked } ) );
		return this.render();

	}

}
